// ctrforce — finite differences as library code (Sophus num_diff, Crocoddyl NumDiff): one
// step rule and one forward/central Jacobian used by every model and every test.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

namespace ctrforce::solver {

enum class DifferenceScheme {
  Forward,  ///< (f(x + h) - f(x)) / h: one evaluation per column, O(h) error
  Central,  ///< (f(x + h) - f(x - h)) / 2h: two per column, O(h^2) error
};

/// Step rule h_j = max(absolute_step, relative_step |x_j|): relative for large entries, absolute
/// near zero (so a zero entry still gets a usable step).
struct NumDiffOptions {
  DifferenceScheme scheme = DifferenceScheme::Central;
  double relative_step = 1e-6;
  double absolute_step = 1e-6;

  double step(double x) const { return std::max(absolute_step, relative_step * std::abs(x)); }
};

/// Jacobian (m, n) of f: R^n -> R^m at x. `steps` (n), if given, overrides the step rule per
/// column (inputs of mixed units); `f0` = f(x) saves one evaluation in the forward scheme.
template <typename Function>
Eigen::MatrixXd numerical_jacobian(Function&& f, const Eigen::VectorXd& x, const NumDiffOptions& options = {},
                                   const Eigen::VectorXd* steps = nullptr, const Eigen::VectorXd* f0 = nullptr) {
  const Eigen::Index n = x.size();
  const bool central = options.scheme == DifferenceScheme::Central;
  Eigen::VectorXd base;
  if (!central) base = f0 ? *f0 : Eigen::VectorXd(f(x));
  Eigen::MatrixXd J;
  Eigen::VectorXd xp = x;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double h = steps ? (*steps)(j) : options.step(x(j));
    xp(j) = x(j) + h;
    const Eigen::VectorXd fp = f(xp);
    Eigen::VectorXd column;
    if (central) {
      xp(j) = x(j) - h;
      column = (fp - Eigen::VectorXd(f(xp))) / (2.0 * h);
    } else {
      column = (fp - base) / h;
    }
    xp(j) = x(j);
    if (j == 0) J.resize(column.size(), n);
    J.col(j) = column;
  }
  if (n == 0) J.resize(central ? 0 : base.size(), 0);
  return J;
}

}  // namespace ctrforce::solver
