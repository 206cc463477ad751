// ctrforce — number lists and location specs from the command line ("0.1,0.2", "tip", "15").
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"

namespace ctrforce {

/// Parse a comma-separated list of finite numbers ("0.1,0.2"). `what` names the option or
/// field in the error; `expected` >= 0 enforces the count.
CTRFORCE_INLINE std::vector<double> parse_number_list(const std::string& text, const std::string& what,
                                                      int expected = -1);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_LISTS)
CTRFORCE_INLINE std::vector<double> parse_number_list(const std::string& text, const std::string& what, int expected) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t\r");
    item = b == std::string::npos ? std::string() : item.substr(b, e - b + 1);
    char* end = nullptr;
    const double v = item.empty() ? 0.0 : std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size())
      throw InputError(what + ": '" + item + "' is not a number (in '" + text + "')");
    if (!std::isfinite(v)) throw InputError(what + ": '" + item + "' is not finite");
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (expected >= 0 && static_cast<int>(out.size()) != expected)
    throw InputError(what + ": expected " + std::to_string(expected) + " values, got " + std::to_string(out.size()) +
                     " (in '" + text + "')");
  return out;
}
#endif

CTRFORCE_INLINE Eigen::VectorXd to_vector(const std::vector<double>& v);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_LISTS)
CTRFORCE_INLINE Eigen::VectorXd to_vector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
#endif

/// Force or sensor locations as fractions of beta_1: "tip" -> {1}; an integer N -> k/N,
/// k = 1..N (N equally spaced points ending at the tip); else a list "f1,f2,..".
CTRFORCE_INLINE std::vector<double> parse_locations(const std::string& spec, const std::string& what);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_LISTS)
CTRFORCE_INLINE std::vector<double> parse_locations(const std::string& spec, const std::string& what) {
  if (spec == "tip") return {1.0};
  const bool integer = !spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos;
  if (integer) {
    const long n = std::strtol(spec.c_str(), nullptr, 10);
    if (n < 1 || n > 1000) throw InputError(what + ": " + spec + " points: need 1..1000");
    std::vector<double> f;
    for (long k = 1; k <= n; ++k) f.push_back(double(k) / double(n));
    return f;
  }
  std::vector<double> f = parse_number_list(spec, what);
  for (double v : f)
    if (!(v > 0.0 && v <= 1.0)) throw InputError(what + ": fraction " + Robot::num(v) + " must be in (0, 1]");
  return f;
}
#endif

/// `--forces`: fixed locations (parse_locations), `free` / `free:K`: K contacts whose arc
/// lengths are estimated (starting at k/K; ObserverOptions::locate_forces), or `line` /
/// `line:K`: a distributed load in K basis functions (pcs/load_basis.hpp; `line`: kLineFunctions).
struct ForceLocationSpec {
  static constexpr int kLineFunctions = 6;
  std::vector<double> fractions;
  bool located = false;
  int line = 0;        ///< basis functions of a line load (0: point forces)
  bool patch = false;  ///< `patch`: a line load as one uniform patch at an unknown place
};

CTRFORCE_INLINE ForceLocationSpec parse_force_locations(const std::string& spec, const std::string& what);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_LISTS)
CTRFORCE_INLINE ForceLocationSpec parse_force_locations(const std::string& spec, const std::string& what) {
  const std::string free = "free";
  if (spec.rfind(free, 0) == 0) {
    const std::string rest = spec.substr(free.size());
    if (!rest.empty() && (rest[0] != ':' || rest.size() == 1))
      throw InputError(what + ": '" + spec + "': expected free or free:K (K contacts)");
    const std::string count = rest.empty() ? "1" : rest.substr(1);
    if (count.find_first_not_of("0123456789") != std::string::npos)
      throw InputError(what + ": '" + spec + "': K in free:K must be a whole number");
    const long k = std::strtol(count.c_str(), nullptr, 10);
    if (k < 1 || k > 16) throw InputError(what + ": free:" + count + " contacts: need 1..16");
    return {parse_locations(count, what), true};
  }
  if (spec == "patch") {
    ForceLocationSpec out;
    out.patch = true;
    return out;
  }
  const std::string line = "line";
  if (spec.rfind(line, 0) == 0) {
    const std::string rest = spec.substr(line.size());
    if (!rest.empty() &&
        (rest[0] != ':' || rest.size() == 1 || rest.find_first_not_of("0123456789", 1) != std::string::npos))
      throw InputError(what + ": '" + spec + "': expected line or line:K (K basis functions, a whole number)");
    const long k = rest.empty() ? ForceLocationSpec::kLineFunctions : std::strtol(rest.c_str() + 1, nullptr, 10);
    if (k < 1 || k > 16)
      throw InputError(what + ": line:" + rest.substr(rest.empty() ? 0 : 1) + ": need 1..16 basis functions");
    ForceLocationSpec out;
    out.line = static_cast<int>(k);
    return out;
  }
  return {parse_locations(spec, what), false};
}
#endif

}  // namespace ctrforce
