// KPCS observer round trips (issue 3, item 6): Cosserat truth -> Estimator -> compare.
#include <cmath>

#include <iostream>
#include <random>
#include <string>
#include <vector>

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

// Issue 25 item 6: kpcs on the Table 1 robot under a hung weight with a 5 % precurvature error and
// 0.5 mm noise (experiment path 1, 20 g), the tip within 1 % of the length after 15 samples. With
// the fixed point capped at 200 sweeps it was 2.6 % (ef86ba3 to 849e468), 0.83 % at e002ff8.
TEST(Observer, KpcsOnATwoTubeLogWithModelError) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table1.toml");
  Robot truth = robot;
  for (Tube& t : truth.tubes) t.precurvature *= 1.05;
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/experiment_path1_20g.toml"), "path 1");
  sc.noise_rms_3d = 0.5e-3;
  sc.noise_seed = 120;
  std::vector<SimulatedSample> sim;
  simulate(truth, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  ObserverOptions o;
  o.method = EstimatorMethod::Kpcs;
  Estimator est(robot, {1.0}, {1.0}, o);
  double error = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const Estimate e = est.update(sim[k].t, sim[k].q, sim[k].measured);
    if (k < 15) continue;
    error += (e.tip - sim[k].true_tip).norm() / sim[k].q.robot_length();
    ++count;
  }
  EXPECT_LT(error / count, 0.01);
}
