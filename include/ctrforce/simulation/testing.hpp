// ctrforce — the test kit: the paper's robots and path, a Cosserat ground truth along any
// actuation path with any loads, sensor sampling of a backbone, shape-error metrics and
// analytic references. Used by the C++ tests and benchmarks, and by users who check their own
// models the same way (defined once here, not in each test).
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/backbone.hpp"
#include "ctrforce/core/config.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat/solver.hpp"
#include "ctrforce/simulation/branch.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "ctrforce/simulation/simulate.hpp"

namespace ctrforce::testing {

using ctrforce::paper_table2_robot;

/// The paper's simulation path (sec. 5.2) at u in [0, 1]: from [pi/4, 0, 0, 0.2, 0.12, 0.06]
/// to [pi/3, pi/5, -pi/3, 0.21, 0.14, 0.07] at a constant slope.
CTRFORCE_INLINE Actuation paper_path(double u);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TESTING)
CTRFORCE_INLINE Actuation paper_path(double u) {
  Eigen::VectorXd q0(6), q1(6);
  q0 << kPi / 4, 0, 0, 0.2, 0.12, 0.06;
  q1 << kPi / 3, kPi / 5, -kPi / 3, 0.21, 0.14, 0.07;
  return Actuation::from_q(q0 + (q1 - q0) * u, 3);
}
#endif

using ctrforce::at_arc_length;
using ctrforce::points_at;

/// Mean distance between two backbones along [0, length], sampled every 1 mm.
CTRFORCE_INLINE double mean_shape_error(const Eigen::VectorXd& s1, const Eigen::Matrix3Xd& p1,
                                        const Eigen::VectorXd& s2, const Eigen::Matrix3Xd& p2, double length);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TESTING)
CTRFORCE_INLINE double mean_shape_error(const Eigen::VectorXd& s1, const Eigen::Matrix3Xd& p1,
                                        const Eigen::VectorXd& s2, const Eigen::Matrix3Xd& p2, double length) {
  double sum = 0;
  int n = 0;
  for (double x = 0; x <= length + 1e-12; x += 1e-3, ++n)
    sum += (at_arc_length(s1, p1, x) - at_arc_length(s2, p2, x)).norm();
  return sum / n;
}
#endif

/// A tracker sample with its Cosserat ground truth.
struct TruthSample {
  double t = 0;
  Actuation q;
  Eigen::Matrix3Xd measured;  ///< (3, NS) with noise
  CosseratResult truth;
};

/// Cosserat truth along `path(u)`, u = k / (samples - 1): loads(q, t) per sample, sensors at
/// fractions of beta_1, Gaussian noise of `noise_rms_3d` (RMS of the 3-D error per sensor),
/// seeded; warm-started along the path (the first sample cold).
CTRFORCE_INLINE std::vector<TruthSample> truth_along(const Robot& robot, const std::function<Actuation(double)>& path,
                                                     int samples, double dt,
                                                     const std::function<Loads(const Actuation&, double)>& loads,
                                                     const std::vector<double>& sensors, double noise_rms_3d = 0.0,
                                                     unsigned seed = 1, CosseratOptions options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TESTING)
CTRFORCE_INLINE std::vector<TruthSample> truth_along(const Robot& robot, const std::function<Actuation(double)>& path,
                                                     int samples, double dt,
                                                     const std::function<Loads(const Actuation&, double)>& loads,
                                                     const std::vector<double>& sensors, double noise_rms_3d,
                                                     unsigned seed, CosseratOptions options) {
  StableBranchFollower follower(robot, options);  // the simulator's physics: stable branches only
  TrackerNoise noise(noise_rms_3d, seed);
  std::vector<TruthSample> out;
  for (int k = 0; k < samples; ++k) {
    TruthSample s;
    s.t = k * dt;
    s.q = path(samples > 1 ? double(k) / (samples - 1) : 0.0);
    const Loads l = loads(s.q, s.t);
    const Actuation next = path(samples > 1 ? std::min(1.0, double(k + 1) / (samples - 1)) : 0.0);
    s.truth = follower.advance(s.q, l, &next).truth;
    s.measured = tracked_points(s.truth.s, s.truth.position, s.truth.rotation, s.truth.twist.row(0).transpose(),
                                s.q.robot_length(), sensors)
                     .positions;
    noise.add(s.measured);
    out.push_back(std::move(s));
  }
  return out;
}
#endif

/// The unloaded shape of one precurved tube (docs/design.md §1: bends toward +x at alpha = 0, rotated
/// by alpha about z): p(s) = Rz(alpha) [(1 - cos ks)/k, 0, sin(ks)/k].
CTRFORCE_INLINE Eigen::Vector3d circular_arc(double kappa, double alpha, double s);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TESTING)
CTRFORCE_INLINE Eigen::Vector3d circular_arc(double kappa, double alpha, double s) {
  const Eigen::Vector3d p = std::abs(kappa) < 1e-12
                                ? Eigen::Vector3d(0, 0, s)
                                : Eigen::Vector3d((1 - std::cos(kappa * s)) / kappa, 0, std::sin(kappa * s) / kappa);
  return Eigen::Vector3d(std::cos(alpha) * p.x() - std::sin(alpha) * p.y(),
                         std::sin(alpha) * p.x() + std::cos(alpha) * p.y(), p.z());
}
#endif

/// Closed-form elastica of a straight cantilever with a dead tip force perpendicular to its
/// axis (Bisshopp & Drucker 1945), alpha = P L^2 / EI: the tip (deflection, axial position) / L.
/// L sqrt(P/EI) = K(k) - F(phi0, k), k^2 = (1 + sin thetaL)/2, sin phi0 = 1/(k sqrt 2).
CTRFORCE_INLINE std::pair<double, double> elastica_tip(double alpha);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TESTING)
CTRFORCE_INLINE std::pair<double, double> elastica_tip(double alpha) {
  auto lhs = [&](double thetaL) {
    const double k = std::sqrt((1 + std::sin(thetaL)) / 2);
    const double phi0 = std::asin(1 / (k * std::sqrt(2.0)));
    return std::comp_ellint_1(k) - std::ellint_1(k, phi0) - std::sqrt(alpha);
  };
  double lo = 1e-12, hi = kPi / 2 - 1e-15;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (lhs(mid) > 0 ? hi : lo) = mid;
  }
  const double thetaL = 0.5 * (lo + hi);
  const double k = std::sqrt((1 + std::sin(thetaL)) / 2);
  const double phi0 = std::asin(1 / (k * std::sqrt(2.0)));
  const double x = 1 - 2 * (std::comp_ellint_2(k) - std::ellint_2(k, phi0)) / std::sqrt(alpha);
  const double z = std::sqrt(2 * std::sin(thetaL) / alpha);
  return {x, z};
}
#endif

}  // namespace ctrforce::testing
