// ctrforce — error types. Bad input throws one of these (always-on checks); broken internal
// invariants use assert (compiled out in release), see STYLE.md "two tiers of errors".
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace ctrforce {

/// Invalid user input: robot file, actuation, loads, options, logs. The message names the
/// file / line / tube / key / field and the rule that was broken.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A solver did not reach its tolerance. Carries the final residual and iteration count so a
/// caller (or a log) can say which sample failed and by how much.
class ConvergenceError : public std::runtime_error {
 public:
  ConvergenceError(const std::string& what, double residual, int iterations)
      : std::runtime_error(what), residual_(residual), iterations_(iterations) {}
  double residual() const noexcept { return residual_; }
  int iterations() const noexcept { return iterations_; }

 private:
  double residual_;
  int iterations_;
};

namespace detail {

/// "[a, b, c]" with enough digits to reproduce a configuration from an error message.
template <typename Derived>
std::string format_vector(const Eigen::DenseBase<Derived>& v) {
  std::ostringstream os;
  os.precision(10);
  os << '[';
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v(i);
  os << ']';
  return os.str();
}

}  // namespace detail
}  // namespace ctrforce
