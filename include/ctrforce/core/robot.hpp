// ctrforce — tubes, robot, actuation, validation, and segmentation of the backbone into
// intervals on which the set of tubes and their precurvatures are constant.
// Conventions: docs/design.md §1 (SI units, base frame = world, tubes numbered from the innermost,
// beta_i = exterior length of tube i, precurvature about the material y axis).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce {

constexpr double kPi = 3.14159265358979323846;

/// One precurved superelastic tube. All lengths in m, moduli in Pa, precurvature in 1/m.
/// The curved part is the DISTAL `curved_length` of the tube.
struct Tube {
  double outer_diameter = 0.0;
  double inner_diameter = 0.0;
  double straight_length = 0.0;
  double curved_length = 0.0;
  double youngs_modulus = 0.0;
  double shear_modulus = 0.0;
  double precurvature = 0.0;

  double length() const { return straight_length + curved_length; }
  /// Second moment of area, m^4: I = pi/64 (OD^4 - ID^4).
  double second_moment() const { return kPi / 64.0 * (std::pow(outer_diameter, 4) - std::pow(inner_diameter, 4)); }
  /// Polar moment, m^4: J = 2 I.
  double polar_moment() const { return 2.0 * second_moment(); }
  double bending_stiffness() const { return youngs_modulus * second_moment(); }  // E I, N m^2
  double torsional_stiffness() const { return shear_modulus * polar_moment(); }  // G J, N m^2
};

/// A concentric tube robot: tubes innermost first, optional sensor locations as fractions of
/// the robot length beta_1 (in tracker-log column order).
struct Robot {
  std::string name;
  std::vector<Tube> tubes;
  std::vector<double> sensor_fractions;

  int tube_count() const { return static_cast<int>(tubes.size()); }

  /// Throws InputError naming `source` (a file name or "robot"), the tube and the key.
  void validate(const std::string& source = "robot") const;

  static std::string num(double v);
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ROBOT)
CTRFORCE_INLINE void Robot::validate(const std::string& source) const {
  auto fail = [&](int tube, const std::string& key, const std::string& why) {
    std::ostringstream os;
    os << source << ": tube " << tube << ": " << key << ' ' << why;
    throw InputError(os.str());
  };
  if (tubes.empty()) throw InputError(source + ": no [[tube]] entries (need at least one tube)");
  for (int i = 0; i < tube_count(); ++i) {
    const Tube& t = tubes[i];
    const int k = i + 1;
    const std::pair<const char*, double> fields[] = {
        {"outer_diameter", t.outer_diameter},   {"inner_diameter", t.inner_diameter},
        {"straight_length", t.straight_length}, {"curved_length", t.curved_length},
        {"youngs_modulus", t.youngs_modulus},   {"shear_modulus", t.shear_modulus},
        {"precurvature", t.precurvature}};
    for (const auto& [key, value] : fields)
      if (!std::isfinite(value)) fail(k, key, "is not finite");
    auto positive = [&](const char* key, double v) {
      if (!(v > 0.0)) fail(k, key, "= " + num(v) + " must be > 0");
    };
    positive("outer_diameter", t.outer_diameter);
    positive("youngs_modulus", t.youngs_modulus);
    positive("shear_modulus", t.shear_modulus);
    if (t.inner_diameter < 0.0) fail(k, "inner_diameter", "= " + num(t.inner_diameter) + " must be >= 0");
    if (t.inner_diameter >= t.outer_diameter)
      fail(k, "inner_diameter", "= " + num(t.inner_diameter) + " must be < outer_diameter = " + num(t.outer_diameter));
    if (t.straight_length < 0.0) fail(k, "straight_length", "= " + num(t.straight_length) + " must be >= 0");
    if (t.curved_length < 0.0) fail(k, "curved_length", "= " + num(t.curved_length) + " must be >= 0");
    if (!(t.length() > 0.0)) fail(k, "straight_length", "+ curved_length must be > 0 (zero total length)");
    if (i > 0 && t.inner_diameter < tubes[i - 1].outer_diameter)
      fail(k, "inner_diameter",
           "= " + num(t.inner_diameter) + " is smaller than the outer_diameter = " + num(tubes[i - 1].outer_diameter) +
               " of tube " + std::to_string(i) + " inside it (tubes cannot nest)");
    // Plausibility: far outside these a value is a typo (wrong unit, missing exponent), and
    // it would fail later as a solver that does not converge, naming no key.
    auto within = [&](const char* key, double v, double lo, double hi, const char* unit) {
      if (v < lo || v > hi)
        fail(k, key, "= " + num(v) + " is implausible: expected " + num(lo) + " to " + num(hi) + " " + unit);
    };
    within("outer_diameter", t.outer_diameter, 1e-5, 0.05, "m");
    within("straight_length", t.straight_length, 0.0, 5.0, "m");
    within("curved_length", t.curved_length, 0.0, 5.0, "m");
    within("youngs_modulus", t.youngs_modulus, 1e5, 1e13, "Pa");
    within("shear_modulus", t.shear_modulus, 1e4, 1e20, "Pa");  // huge: a torsionally rigid tube
    if (std::abs(t.precurvature) * t.outer_diameter / 2 > 0.5)
      fail(k, "precurvature",
           "= " + num(t.precurvature) + " is implausible: the bending strain |precurvature| * outer_diameter / 2 = " +
               num(std::abs(t.precurvature) * t.outer_diameter / 2) + " exceeds 0.5");
  }
  for (std::size_t j = 0; j < sensor_fractions.size(); ++j) {
    const double f = sensor_fractions[j];
    if (!std::isfinite(f) || f <= 0.0 || f > 1.0)
      throw InputError(source + ": sensor " + std::to_string(j + 1) + ": fraction = " + num(f) + " must be in (0, 1]");
  }
}

CTRFORCE_INLINE std::string Robot::num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}
#endif  // CTRFORCE_DEFINE_ROBOT

/// Actuation q = [alpha_1..alpha_n, beta_1..beta_n] (docs/design.md §1): alpha_i (rad) rotates tube i's
/// proximal end about z; beta_i (m) is its EXTERIOR length, its tip is at s = beta_i.
struct Actuation {
  Eigen::VectorXd alpha;
  Eigen::VectorXd beta;

  Actuation() = default;
  Actuation(Eigen::VectorXd alpha_rad, Eigen::VectorXd beta_m) : alpha(std::move(alpha_rad)), beta(std::move(beta_m)) {}

  /// Stacked q = [alpha; beta], size 2n.
  Eigen::VectorXd q() const;
  /// Split a stacked q = [alpha; beta]. Throws InputError for an odd length, or for a length
  /// other than 2 `tube_count` when that is given (>= 0).
  static Actuation from_q(const Eigen::VectorXd& q, int tube_count = -1);
  double robot_length() const { return beta(0); }

  /// Throws InputError: wrong count, non-finite value, ordering or length violated.
  void validate(const Robot& robot, const std::string& source = "actuation") const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ROBOT)
CTRFORCE_INLINE Eigen::VectorXd Actuation::q() const {
  Eigen::VectorXd out(alpha.size() + beta.size());
  out << alpha, beta;
  return out;
}

CTRFORCE_INLINE Actuation Actuation::from_q(const Eigen::VectorXd& q, int tube_count) {
  if (q.size() % 2 != 0 || (tube_count >= 0 && q.size() != 2 * tube_count))
    throw InputError("actuation q: expected " +
                     (tube_count >= 0 ? std::to_string(2 * tube_count) : std::string("an even number of")) +
                     " values [alpha_1..alpha_n, beta_1..beta_n], got " + std::to_string(q.size()));
  const Eigen::Index n = q.size() / 2;
  return Actuation(q.head(n), q.tail(n));
}

CTRFORCE_INLINE void Actuation::validate(const Robot& robot, const std::string& source) const {
  const int n = robot.tube_count();
  if (alpha.size() != n)
    throw InputError(source + ": expected " + std::to_string(n) + " alpha values, got " + std::to_string(alpha.size()));
  if (beta.size() != n)
    throw InputError(source + ": expected " + std::to_string(n) + " beta values, got " + std::to_string(beta.size()));
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(alpha(i))) throw InputError(source + ": alpha_" + std::to_string(i + 1) + " is not finite");
    if (!std::isfinite(beta(i))) throw InputError(source + ": beta_" + std::to_string(i + 1) + " is not finite");
  }
  for (int i = 0; i < n; ++i) {
    const std::string b = "beta_" + std::to_string(i + 1);
    if (!(beta(i) > 0.0)) throw InputError(source + ": " + b + " = " + Robot::num(beta(i)) + " must be > 0");
    if (beta(i) > robot.tubes[i].length() * (1.0 + 1e-12))
      throw InputError(source + ": " + b + " = " + Robot::num(beta(i)) + " exceeds the length of tube " +
                       std::to_string(i + 1) + " (" + Robot::num(robot.tubes[i].length()) + " m)");
    if (i > 0 && beta(i) > beta(i - 1))
      throw InputError(source + ": " + b + " = " + Robot::num(beta(i)) + " exceeds beta_" + std::to_string(i) + " = " +
                       Robot::num(beta(i - 1)) + " (need beta_1 >= beta_2 >= ... > 0)");
  }
}
#endif  // CTRFORCE_DEFINE_ROBOT

/// Arc length (m) where tube i's curved part starts, clipped to the base: max(0, beta_i - c_i).
CTRFORCE_INLINE double curved_start(const Tube& tube, double beta);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ROBOT)
CTRFORCE_INLINE double curved_start(const Tube& tube, double beta) { return std::max(0.0, beta - tube.curved_length); }
#endif

/// An interval [s_begin, s_end] of the exterior backbone on which tubes 0..tube_count-1 are
/// present and each has a constant precurvature (1/m, 0 on its straight part).
struct Section {
  double s_begin = 0.0;
  double s_end = 0.0;
  int tube_count = 0;
  Eigen::VectorXd precurvature;  // size n (all tubes); 0 for absent or straight
  double length() const { return s_end - s_begin; }
};

/// Sorted unique transition points in [0, beta_1]: 0, every tube tip and every
/// straight-to-curved boundary that lies in front of the base.
CTRFORCE_INLINE std::vector<double> transition_points(const Robot& robot, const Actuation& q);

/// The transition points and the `extra_breaks` inside (0, beta_1), sorted and merged, into
/// `out` (its storage reused).
CTRFORCE_INLINE void break_points_into(const Robot& robot, const Actuation& q, const std::vector<double>& extra_breaks,
                                       std::vector<double>& out);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ROBOT)
CTRFORCE_INLINE std::vector<double> transition_points(const Robot& robot, const Actuation& q) {
  std::vector<double> out;
  break_points_into(robot, q, {}, out);
  return out;
}

CTRFORCE_INLINE void break_points_into(const Robot& robot, const Actuation& q, const std::vector<double>& extra_breaks,
                                       std::vector<double>& out) {
  const double merge = 1e-12 * std::max(1.0, q.beta(0));
  out.assign(1, 0.0);
  for (int i = 0; i < robot.tube_count(); ++i) {
    out.push_back(q.beta(i));
    out.push_back(curved_start(robot.tubes[i], q.beta(i)));
  }
  for (double b : extra_breaks)
    if (b > merge && b < q.beta(0) - merge) out.push_back(b);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end(), [&](double a, double b) { return b - a <= merge; }), out.end());
}
#endif

/// Split [0, beta_1] at the transition points (plus any `extra_breaks`, e.g. point-force
/// locations) into sections with a constant tube set and constant precurvatures.
CTRFORCE_INLINE std::vector<Section> segment(const Robot& robot, const Actuation& q,
                                             const std::vector<double>& extra_breaks = {});

/// segment() into `out`, with `points` as scratch, reusing both one's storage: once they have
/// grown to the problem's size nothing is allocated (the exact solver segments every solve).
CTRFORCE_INLINE void segment_into(const Robot& robot, const Actuation& q, const std::vector<double>& extra_breaks,
                                  std::vector<Section>& out, std::vector<double>& points);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ROBOT)
CTRFORCE_INLINE std::vector<Section> segment(const Robot& robot, const Actuation& q,
                                             const std::vector<double>& extra_breaks) {
  std::vector<Section> sections;
  std::vector<double> points;
  segment_into(robot, q, extra_breaks, sections, points);
  return sections;
}

CTRFORCE_INLINE void segment_into(const Robot& robot, const Actuation& q, const std::vector<double>& extra_breaks,
                                  std::vector<Section>& out, std::vector<double>& points) {
  const int n = robot.tube_count();
  break_points_into(robot, q, extra_breaks, points);
  out.resize(points.size() - 1);
  for (std::size_t j = 0; j + 1 < points.size(); ++j) {
    Section& sec = out[j];
    sec.s_begin = points[j];
    sec.s_end = points[j + 1];
    sec.tube_count = 0;
    const double mid = 0.5 * (sec.s_begin + sec.s_end);
    sec.precurvature.setZero(n);
    for (int i = 0; i < n; ++i) {
      if (q.beta(i) <= mid) break;  // tubes are nested: beta_i non-increasing
      sec.tube_count = i + 1;
      if (mid >= curved_start(robot.tubes[i], q.beta(i))) sec.precurvature(i) = robot.tubes[i].precurvature;
    }
  }
}
#endif

}  // namespace ctrforce
