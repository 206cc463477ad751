// Shared fixtures for the C++ tests: the paper's robots built in code (independent of the
// TOML reader) and small helpers.
#pragma once
#include <cmath>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce::test {

inline Tube tube(double od, double id, double ls, double lc, double kappa, double E = 70e9, double G = 26.31e9) {
  return Tube{od, id, ls, lc, E, G, kappa};
}

/// Paper Table 2.
inline Robot table2_robot() {
  Robot r;
  r.tubes = {tube(0.515e-3, 0.385e-3, 0.165, 0.100, 6.46), tube(0.76e-3, 0.55e-3, 0.105, 0.050, 6.2),
             tube(0.9e-3, 0.8e-3, 0.085, 0.050, 5.0)};
  return r;
}

inline Actuation make_q(std::initializer_list<double> alpha, std::initializer_list<double> beta) {
  Eigen::VectorXd a(alpha.size()), b(beta.size());
  int i = 0;
  for (double v : alpha) a(i++) = v;
  i = 0;
  for (double v : beta) b(i++) = v;
  return Actuation(a, b);
}

/// Solver options for comparisons with analytic references: these tests check the model, so
/// integration error must be far below the tolerances they assert.
inline CosseratOptions tight_options(CosseratIntegrator integrator = CosseratIntegrator::RungeKutta) {
  CosseratOptions o;
  o.integrator = integrator;
  o.relative_tolerance = 1e-11;
  o.absolute_tolerance = 1e-13;
  o.residual_tolerance = 1e-10;
  return o;
}

}  // namespace ctrforce::test

#include <functional>
#include <random>

#include "ctrforce/loads.hpp"

namespace ctrforce::test {

/// The paper's simulation path (sec. 5.2) at u in [0, 1].
inline Actuation paper_path(double u) {
  Eigen::VectorXd q0(6), q1(6);
  q0 << kPi / 4, 0, 0, 0.2, 0.12, 0.06;
  q1 << kPi / 3, kPi / 5, -kPi / 3, 0.21, 0.14, 0.07;
  return Actuation::from_q(q0 + (q1 - q0) * u);
}

/// A simulated tracker sample with its Cosserat ground truth.
struct SimSample {
  double t = 0;
  Actuation q;
  Eigen::Matrix3Xd measured;  // (3, NS), noise added
  CosseratResult truth;
};

/// Cosserat truth along the paper path: `loads(q, t)` per sample, sensors at fractions of
/// beta_1 (interpolated on the 1 mm backbone samples), Gaussian noise of `noise_rms` per
/// sensor position (RMS of the 3-D error), seeded.
inline std::vector<SimSample> simulate(const Robot& robot, int samples, double dt,
                                       const std::function<Loads(const Actuation&, double)>& loads,
                                       const std::vector<double>& sensors, double noise_rms = 0.0, unsigned seed = 1) {
  CosseratSolver solver(robot);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise_rms / std::sqrt(3.0));
  Eigen::VectorXd guess = Eigen::VectorXd::Zero(solver.unknown_count());
  std::vector<SimSample> out;
  for (int k = 0; k < samples; ++k) {
    SimSample s;
    s.t = k * dt;
    s.q = paper_path(double(k) / (samples - 1));
    s.truth = k == 0 ? solver.solve(s.q, loads(s.q, s.t)) : solver.solve(s.q, loads(s.q, s.t), guess);
    guess = s.truth.unknowns;
    s.measured.resize(3, static_cast<Eigen::Index>(sensors.size()));
    for (std::size_t j = 0; j < sensors.size(); ++j) {
      const double sj = sensors[j] * s.q.robot_length();
      Eigen::Index i = 0;
      while (i + 2 < s.truth.s.size() && s.truth.s(i + 1) < sj) ++i;
      const double w = (sj - s.truth.s(i)) / (s.truth.s(i + 1) - s.truth.s(i));
      s.measured.col(static_cast<Eigen::Index>(j)) = (1 - w) * s.truth.position.col(i) + w * s.truth.position.col(i + 1);
      if (noise_rms > 0)
        for (int c = 0; c < 3; ++c) s.measured(c, static_cast<Eigen::Index>(j)) += gauss(rng);
    }
    out.push_back(std::move(s));
  }
  return out;
}

/// Position on a sampled backbone (s, positions) at arc length x (linear interpolation).
inline Eigen::Vector3d at_arc_length(const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p, double x) {
  Eigen::Index i = 0;
  while (i + 2 < s.size() && s(i + 1) < x) ++i;
  const double w = std::clamp((x - s(i)) / (s(i + 1) - s(i)), 0.0, 1.0);
  return (1 - w) * p.col(i) + w * p.col(i + 1);
}

/// Mean distance between two backbones along [0, length], sampled every 1 mm.
inline double mean_shape_error(const Eigen::VectorXd& s1, const Eigen::Matrix3Xd& p1, const Eigen::VectorXd& s2,
                               const Eigen::Matrix3Xd& p2, double length) {
  double sum = 0;
  int n = 0;
  for (double x = 0; x <= length + 1e-12; x += 1e-3, ++n)
    sum += (at_arc_length(s1, p1, x) - at_arc_length(s2, p2, x)).norm();
  return sum / n;
}

}  // namespace ctrforce::test
