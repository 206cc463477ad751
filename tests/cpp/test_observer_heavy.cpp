// KPCS observer round trips under load: heavy hung weights, model mismatch and noise, Theorem 3 along a run.
#include <cmath>

#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include <algorithm>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

namespace {

Robot with_precurvature_scaled(Robot r, double factor) {
  for (auto& t : r.tubes) t.precurvature *= factor;
  return r;
}

struct HeavyRun {
  std::size_t samples = 0;
  double median_force_error = 0.0;  // |F - F_true| / |F_true|
  double median_je_est = 0.0, median_je_known = 0.0;
};

// Paper sec. 5.4 analogue: the two-tube prototype carrying a hung weight on Table 3's path 1
// (first 200 samples). The estimator has the nominal robot and starts force-free (20 g: 0.2 N,
// a 6 cm tip deflection, away from the truth); statistics after the load transient (sample 100).
HeavyRun heavy_run(const std::string& scenario, double precurvature_factor, double noise_rms_3d) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot nominal = load_robot(root + "/robots/paper_table1.toml");
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/" + scenario), scenario);
  sc.noise_rms_3d = noise_rms_3d;
  sc.noise_seed = 120;
  sc.waypoints = {sc.waypoints[0], sc.path()[199].q()};
  std::vector<SimulatedSample> sim;
  simulate(with_precurvature_scaled(nominal, precurvature_factor), sc,
           [&](const SimulatedSample& s) { sim.push_back(s); });
  Estimator est(nominal, {1.0}, {1.0}, kpcs());
  PcsModel known(nominal, {1.0}, {1.0});
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(2);
  std::vector<double> force_error, je_est, je_known;
  HeavyRun out;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const SimulatedSample& s = sim[k];
    const Estimate e = est.update(s.t, s.q, s.measured);              // throws if the estimator gives up
    const PcsState kn = known.solve(s.q, s.true_force, tau0, false);  // the known weight, tracked
    ++out.samples;
    if (k < 100) continue;
    const double L = s.q.robot_length();
    force_error.push_back((e.forces.col(0) - s.true_force).norm() / s.true_force.norm());
    je_est.push_back((e.tip - s.true_tip).norm() / L);
    je_known.push_back((kn.tip - s.true_tip).norm() / L);
  }
  out.median_force_error = median(force_error);
  out.median_je_est = median(je_est);
  out.median_je_known = median(je_known);
  return out;
}

}  // namespace

TEST(Observer, HeavyHungWeightIsRecovered) {
  // 10 g: one equilibrium branch along these samples (with 20 g the truth snaps at sample 91).
  const HeavyRun r = heavy_run("experiment_path1_10g.toml", 1.0, 0.0);
  EXPECT_EQ(r.samples, 200u);
  EXPECT_LT(r.median_force_error, 0.03);
  EXPECT_LT(r.median_je_est, 0.001);  // 0.1 mm on a 0.1 m robot
}

TEST(Observer, HeavyHungWeightWithModelMismatchAndNoise) {
  // Truth: precurvatures +5 % and 0.5 mm tracker noise. The force absorbs part of the model
  // error (paper sec. 5.4: "unexpected forces ... compensate for some of the uncertainties"),
  // so the shape gets better than with the known weight while the force is off by ~10 %.
  const HeavyRun r = heavy_run("experiment_path1_20g.toml", 1.05, 0.5e-3);
  EXPECT_EQ(r.samples, 200u);
  EXPECT_LT(r.median_force_error, 0.15);
  EXPECT_LT(r.median_je_est, 0.01);
  EXPECT_LT(r.median_je_est, 0.8 * r.median_je_known) << r.median_je_est << " vs " << r.median_je_known;
}

TEST(Observer, Theorem3ConditionHoldsForTheModesOfThePapersTipForceRun) {
  // Theorem 3's condition a_11 + k a_21 < rhs evaluated on the nonlinear model. a_11: the
  // largest ratio |f(z + e) - f(z) - A e| / |e| of the drift's departure from the mode's
  // linear model over perturbations e around each mode's linearisation point (up to 0.5 mN
  // and 5e-3 1/m; scaled coordinates); A is the drift's exact derivative there, so a_11 is
  // small. a_21: the Lipschitz ratio of the diffusion |g(z + e) - g(z)| / |e| per unit omega_F,
  // g = omega_F |J_tauF^T tau_L| / force_scale (eq. 12, scaled). The deterministic condition
  // (a_21 = 0) must hold for every mode, and so must the stochastic one for noise levels
  // omega_F up to omega_max = (rhs - a_11) / (k a_21) > 0 (printed).
  const auto sim = simulate(table2_robot(), 160, 0.01, tip_load, {1.0});
  ObserverOptions o = kpcs();
  o.switching = Switching::Dwell;
  Estimator est(table2_robot(), {1.0}, {1.0}, o);
  const PcsModel& model = est.model();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  int modes = 0;
  int last_mode = -1;
  for (const auto& s : sim) {
    est.update(s.t, s.q, s.measured);
    const ObserverMode& m = est.mode();
    if (m.index == last_mode) continue;
    last_mode = m.index;
    ++modes;
    const Actuation q = Actuation::from_q(m.q_lin, 3);
    const Eigen::VectorXd z = m.z_lin;
    const int nx = static_cast<int>(z.size());
    const PcsJacobians J =
        model.jacobians(q, Eigen::Map<const Eigen::Matrix3Xd>(z.data(), 3, 1) * o.force_scale, z.tail(3), false, true);
    auto drift_and_diffusion = [&](const Eigen::VectorXd& zz) {
      const PcsState st =
          model.evaluate(q, Eigen::Map<const Eigen::Matrix3Xd>(zz.data(), 3, 1) * o.force_scale, zz.tail(3));
      Eigen::VectorXd f = Eigen::VectorXd::Zero(nx);
      f.tail(3) = -o.gamma * o.pi * J.J_tautau.transpose() * st.tau_L;
      return std::pair<Eigen::VectorXd, double>(f, (J.J_tauF.transpose() * st.tau_L).norm() / o.force_scale);
    };
    const auto [f0, g0] = drift_and_diffusion(z);
    double a11 = 0.0, a21 = 0.0;
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd e(nx);
      for (int i = 0; i < nx; ++i) e(i) = (i < 3 ? 0.05 : 0.005) * uni(rng);
      const auto [f1, g1] = drift_and_diffusion(z + e);
      a11 = std::max(a11, (f1 - f0 - m.A * e).norm() / e.norm());
      a21 = std::max(a21, std::abs(g1 - g0) / e.norm());
    }
    const Theorem3 t3 = theorem3(m);
    EXPECT_TRUE(t3.holds(a11, 0.0)) << "mode " << m.index << ": a11 " << a11 << " vs rhs " << t3.rhs;
    const double omega_max = (t3.rhs - a11) / (t3.k * a21);
    EXPECT_GT(omega_max, 0.0);
    // k and rhs from an independent solve of the Theorem's Lyapunov equation: its Kronecker
    // form (I x A0t^T + A0t^T x I) vec W = -2 vec I by dense LU, not lyapunov.hpp's solver.
    const Eigen::Index nz = m.A.rows();
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(nz, nz);
    const Eigen::MatrixXd At = (m.A - m.L * m.C + t3.theta * I).transpose();
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(nz * nz, nz * nz);
    for (Eigen::Index a = 0; a < nz; ++a) {
      K.block(a * nz, a * nz, nz, nz) += At;
      for (Eigen::Index b = 0; b < nz; ++b) K.block(a * nz, b * nz, nz, nz) += At(a, b) * I;
    }
    const Eigen::VectorXd vecW = K.partialPivLu().solve(-2.0 * Eigen::Map<const Eigen::VectorXd>(I.data(), nz * nz));
    const Eigen::MatrixXd W = Eigen::Map<const Eigen::MatrixXd>(vecW.data(), nz, nz);
    const Eigen::VectorXd lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (W + W.transpose())).eigenvalues();
    const double k_ref = (m.L.transpose() * W).norm() / lambda.maxCoeff();
    const double rhs_ref = 0.5 + t3.theta * lambda.minCoeff() / lambda.maxCoeff();
    EXPECT_NEAR(t3.k, k_ref, 1e-8 * k_ref) << "mode " << m.index;
    EXPECT_NEAR(t3.rhs, rhs_ref, 1e-8 * rhs_ref) << "mode " << m.index;
    EXPECT_EQ(t3.holds(a11, a21), a11 + k_ref * a21 < rhs_ref);
    EXPECT_GT(t3.rhs, 0.5);
    std::cout << "[ Theorem 3 ] mode " << m.index << ": a11 = " << a11 << ", k = " << t3.k << ", rhs = " << t3.rhs
              << ", a21 / omega_F = " << a21 << ", holds for omega_F < " << omega_max << " N/sqrt(s)\n";
  }
  EXPECT_EQ(modes, 4);  // dwell 40 over 160 samples
}
