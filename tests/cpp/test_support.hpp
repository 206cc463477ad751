// Shared fixtures for the C++ tests over the library's test kit (ctrforce/simulation/testing.hpp).
#pragma once
#include <cmath>

#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/testing.hpp"

namespace ctrforce::test {

inline Tube tube(double od, double id, double ls, double lc, double kappa, double E = 70e9, double G = 26.31e9) {
  return Tube{od, id, ls, lc, E, G, kappa};
}

/// Two fully curved tubes of length L with no transmission, bifurcation parameter lambda: their
/// relative twist obeys psi'' = c sin psi, psi'(L) = 0 (c returned in *c_out), so at psi(0) = pi
/// the straight-twist equilibrium is stable iff lambda = L sqrt(c) < pi / 2.
inline Robot torsion_pair(double lambda, double L, double* c_out = nullptr) {
  Tube a = tube(0.515e-3, 0.385e-3, 0.0, L, 1.0), b = tube(0.76e-3, 0.55e-3, 0.0, L, 1.0);
  const double EI1 = a.bending_stiffness(), EI2 = b.bending_stiffness();
  const double g = EI1 * EI2 / (EI1 + EI2) * (1 / a.torsional_stiffness() + 1 / b.torsional_stiffness());
  a.precurvature = b.precurvature = lambda / (L * std::sqrt(g));
  if (c_out) *c_out = a.precurvature * b.precurvature * g;
  Robot r;
  r.tubes = {a, b};
  return r;
}

/// Paper Table 2 (the test kit's robot).
inline Robot table2_robot() { return testing::paper_table2_robot(); }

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

#include <algorithm>
#include <functional>
#include <random>

#include "ctrforce/core/loads.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce::test {

/// The paper's constant tip force (PCC tip error 25-35 % of beta_1 on its path) and its load.
inline const Eigen::Vector3d kTipForce(0, 0.03, 0);
inline Loads tip_load(const Actuation& q, double) { return Loads::tip(kTipForce, q.robot_length()); }

/// The paper's switched observer (test_observer*.cpp test it; the default method is the IEKF).
inline ObserverOptions kpcs() {
  ObserverOptions o;
  o.method = EstimatorMethod::Kpcs;
  return o;
}

using testing::at_arc_length;
using testing::mean_shape_error;
using testing::paper_path;
using SimSample = testing::TruthSample;

/// Three sensors at 1/3, 2/3 and 1 of the length (issue 27's setting).
inline const std::vector<double> kThirds{1.0 / 3, 2.0 / 3, 1.0};

/// The middle value (the upper one of an even count; 0 for none) and the mean of a run's scores.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
inline double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

/// Cosserat truth along the paper path (the test kit's truth_along).
inline std::vector<SimSample> simulate(const Robot& robot, int samples, double dt,
                                       const std::function<Loads(const Actuation&, double)>& loads,
                                       const std::vector<double>& sensors, double noise_rms_3d = 0.0,
                                       unsigned seed = 1) {
  return testing::truth_along(robot, paper_path, samples, dt, loads, sensors, noise_rms_3d, seed);
}

}  // namespace ctrforce::test
