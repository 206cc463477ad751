// KPCS observer round trips (issue 3, item 6): Cosserat truth -> Estimator -> compare.
#include <cmath>

#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include <algorithm>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/observer.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/simulate.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

namespace {

/// The paper's switched observer (this file tests it; the default method is the IEKF).
ObserverOptions kpcs() {
  ObserverOptions o;
  o.method = EstimatorMethod::Kpcs;
  return o;
}

const Eigen::Vector3d kTipForce(0, 0.03, 0);  // PCC tip error 25-35 % of beta_1 on this path

Loads tip_load(const Actuation& q, double) { return Loads::tip(kTipForce, q.robot_length()); }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.dot(b) / (a.norm() * b.norm()), -1.0, 1.0)) * 180 / kPi;
}

std::vector<Estimate> run(Estimator& est, const std::vector<SimSample>& sim) {
  std::vector<Estimate> out;
  for (const auto& s : sim) out.push_back(est.update(s.t, s.q, s.measured));
  return out;
}

}  // namespace

TEST(Observer, ScenarioHasThePapersUnloadedModelError) {
  const auto sim = simulate(table2_robot(), 50, 0.01, tip_load, {1.0});
  const PcsModel pcc(table2_robot(), {}, {1.0});
  double mean = 0;
  for (const auto& s : sim) mean += (pcc.pcc(s.q, false).tip - s.truth.tip_position()).norm() / s.q.robot_length();
  mean /= sim.size();
  EXPECT_GT(mean, 0.25);  // paper Fig. 4(a): 25-35 % of the robot length
  EXPECT_LT(mean, 0.35);
}

TEST(Observer, ConstantTipForceFromTipSensorWithoutNoise) {
  const auto sim = simulate(table2_robot(), 400, 0.01, tip_load, {1.0});
  Estimator est(table2_robot(), {1.0}, {1.0}, kpcs());
  const auto e = run(est, sim);
  for (std::size_t k = 200; k < e.size(); ++k) {  // after convergence
    const Eigen::Vector3d F = e[k].forces.col(0);
    EXPECT_LT(std::abs(F.norm() - kTipForce.norm()) / kTipForce.norm(), 0.05) << k;
    EXPECT_LT(angle_deg(F, kTipForce), 5.0) << k;
    EXPECT_LT((e[k].tip - sim[k].truth.tip_position()).norm(), 0.005 * sim[k].q.robot_length()) << k;
  }
  // Force-free start: the first estimate is one trust-region step away from zero.
  EXPECT_LE(e[0].forces.col(0).lpNorm<Eigen::Infinity>(), est.options().max_force_step * (1 + 1e-12));
}

TEST(Observer, TipForceWithHalfMillimetreNoise) {
  const auto sim = simulate(table2_robot(), 400, 0.01, tip_load, {1.0}, 0.5e-3, 42);
  Estimator est(table2_robot(), {1.0}, {1.0}, kpcs());
  const auto e = run(est, sim);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  for (std::size_t k = 200; k < e.size(); ++k, ++n) mean += e[k].forces.col(0);
  mean /= n;
  EXPECT_LT((mean - kTipForce).norm() / kTipForce.norm(), 0.15);
  EXPECT_TRUE(std::all_of(e.begin(), e.end(), [](const Estimate& x) { return x.forces.allFinite(); }));
}

TEST(Observer, SlowlyVaryingTipForceIsTracked) {
  auto force = [](double t) { return Eigen::Vector3d(0.005, 0.025 + 0.01 * std::sin(2 * kPi * t / 4.0), 0.0); };
  const auto sim =
      simulate(table2_robot(), 400, 0.01,
               [&](const Actuation& q, double t) { return Loads::tip(force(t), q.robot_length()); }, {1.0});
  Estimator est(table2_robot(), {1.0}, {1.0}, kpcs());
  const auto e = run(est, sim);
  double worst = 0;
  for (std::size_t k = 150; k < e.size(); ++k) worst = std::max(worst, (e[k].forces.col(0) - force(sim[k].t)).norm());
  EXPECT_LT(worst, 0.1 * 0.035);  // within 10 % of the peak force while it moves
}

class ObserverDistributed : public ::testing::TestWithParam<int> {};

TEST_P(ObserverDistributed, ShapeErrorAlongTheBackboneBelowPaperFigure) {
  const int k = GetParam();  // k point forces from k sensors at j/k of the length
  std::vector<double> f;
  for (int j = 1; j <= k; ++j) f.push_back(double(j) / k);
  auto load = [](const Actuation& q, double) {
    Loads l;
    // 0.4 N/m: the unloaded PCC model's tip error is ~28 % of beta_1 (mean shape error ~10 %),
    // a harder case than the paper's Fig. 4c (~10 % tip error, scenarios/paper_distributed_*.toml).
    l.distributed_forces.push_back({0.0, q.robot_length(), Eigen::Vector3d(0, 0.4, 0)});
    return l;
  };
  const auto sim = simulate(table2_robot(), 300, 0.01, load, f);
  Estimator est(table2_robot(), f, f, kpcs());
  double mean = 0;
  int n = 0;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    est.update(sim[i].t, sim[i].q, sim[i].measured);
    if (i >= sim.size() / 2) {
      const PcsState shape = est.shape();
      mean +=
          mean_shape_error(shape.s, shape.position, sim[i].truth.s, sim[i].truth.position, sim[i].q.robot_length()) /
          sim[i].q.robot_length();
      ++n;
    }
  }
  EXPECT_LT(mean / n, 0.025);  // paper Fig. 9: ~2.5 % of the length
}

INSTANTIATE_TEST_SUITE_P(Points, ObserverDistributed, ::testing::Values(3, 15));

TEST(Observer, GainPlacesEigenvaluesLeftOfMinusTheta) {
  const auto sim = simulate(table2_robot(), 90, 0.01, tip_load, {1.0});
  for (double damping : {0.0, 3.0}) {
    ObserverOptions o = kpcs();
    o.switching = Switching::Dwell;
    o.force_damping = damping;
    Estimator est(table2_robot(), {1.0}, {1.0}, o);
    for (const auto& s : sim) {
      est.update(s.t, s.q, s.measured);
      const ObserverMode& m = est.mode();
      const Eigen::VectorXcd eig = (m.A - m.L * m.C).eigenvalues();  // the design, all rows
      EXPECT_LE(eig.real().maxCoeff(), -m.theta * (1 - 1e-6));
      EXPECT_NEAR(m.max_real_eig_design, eig.real().maxCoeff(), 1e-9 * m.theta);
      // Theorem 3's W solves its own Lyapunov equation and is positive definite.
      const Theorem3 t3 = theorem3(m);
      const Eigen::Index nz = m.A.rows();
      const Eigen::MatrixXd A0t = m.A - m.L * m.C + t3.theta * Eigen::MatrixXd::Identity(nz, nz);
      EXPECT_LT((A0t.transpose() * t3.W + t3.W * A0t + 2 * Eigen::MatrixXd::Identity(nz, nz)).norm(),
                1e-10 * std::max(1.0, A0t.norm() * t3.W.norm()));
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(t3.W).eigenvalues().minCoeff(), 0.0);
      EXPECT_LT(m.max_real_eig_closed_loop, 0.0);
      if (damping == 0.0)
        EXPECT_NEAR(m.max_real_eig_closed_loop, m.max_real_eig_design, 1e-9 * m.theta);
      else
        EXPECT_GT(m.max_real_eig_closed_loop, m.max_real_eig_design);  // damped: slower, never faster
    }
    EXPECT_EQ(est.mode().index, 2);  // dwell time 40: modes at samples 1, 41, 81
  }
}

TEST(Observer, StateSwitchingOption) {
  const auto sim = simulate(table2_robot(), 200, 0.01, tip_load, {1.0});
  ObserverOptions o = kpcs();
  o.switching = Switching::State;
  o.dwell_samples = 1000;  // only state-based switches
  Estimator est(table2_robot(), {1.0}, {1.0}, o);
  const auto e = run(est, sim);
  EXPECT_GT(est.mode().index, 0);
  EXPECT_LT((e.back().forces.col(0) - kTipForce).norm(), 0.05 * kTipForce.norm());
}

TEST(Observer, BadSamplesAndOptionsAreErrors) {
  Estimator est(table2_robot(), {1.0}, {1.0}, kpcs());
  const Actuation q = paper_path(0.0);
  Eigen::Matrix3Xd two(3, 2);
  two.setZero();
  EXPECT_THROW(est.update(0.0, q, two), InputError);
  Eigen::Matrix3Xd one(3, 1);
  one << 0.05, 0.01, 0.18;
  est.update(1.0, q, one);
  try {
    est.update(0.5, q, one);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("goes backwards"), std::string::npos);
  }
  ObserverOptions bad;
  bad.theta = -1;
  EXPECT_THROW(Estimator(table2_robot(), {1.0}, {1.0}, bad), InputError);
  EXPECT_THROW(Estimator(table2_robot(), {}, {1.0}), InputError);
}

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

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Paper sec. 5.4 analogue: the two-tube prototype carrying a hung weight on Table 3's path 1
// (first 200 samples). The estimator has the nominal robot and starts force-free (20 g: 0.2 N,
// a 6 cm tip deflection, away from the truth); statistics after the load transient (sample 100).
HeavyRun heavy_run(const std::string& scenario, double precurvature_factor, double noise_rms) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot nominal = load_robot(root + "/robots/paper_table1.toml");
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/" + scenario), scenario);
  sc.noise_rms = noise_rms;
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
    EXPECT_TRUE(t3.holds(a11, 0.99 * omega_max * a21));
    EXPECT_FALSE(t3.holds(a11, 1.01 * omega_max * a21));
    EXPECT_GT(t3.rhs, 0.5);
    std::cout << "[ Theorem 3 ] mode " << m.index << ": a11 = " << a11 << ", k = " << t3.k << ", rhs = " << t3.rhs
              << ", a21 / omega_F = " << a21 << ", holds for omega_F < " << omega_max << " N/sqrt(s)\n";
  }
  EXPECT_EQ(modes, 4);  // dwell 40 over 160 samples
}
