// The iekf's learned noise levels (estimator/noise_learner.hpp): the statistics converge to the
// values that generated them, given values are held, floors hold; and in the estimator, on
// Cosserat logs at two noise levels, the learned tracker noise is the log's, and behind a turning
// force the learned intensity follows the force instead of its start-up.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/estimator/noise_learner.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/simulate.hpp"

using namespace ctrforce;

namespace {

// Residual evidence of two sensors with noise 0.2 and 0.7 mm: |e_k|^2 over the 3 - t_k
// coordinates the fit left (t = 0.9: it absorbed 30 % of the noise).
NoiseLearner fed_positions(const ObserverOptions& o, int samples) {
  NoiseLearner learner(o, 2);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  const Eigen::Vector2d sigma(0.2e-3, 0.7e-3);
  for (int k = 0; k < samples; ++k) {
    Eigen::VectorXd squared(2), coordinates = Eigen::VectorXd::Constant(2, 2.1);
    for (int s = 0; s < 2; ++s) {
      double e2 = 0.0;
      for (int c = 0; c < 3; ++c) e2 += std::pow(n01(rng) * sigma(s), 2);
      squared(s) = 0.7 * e2;
    }
    learner.observe_positions(squared, coordinates);
  }
  return learner;
}

// The defaults study's turning profile on the Table 2 robot: a 0.29 N tip force turning at
// 45 deg/s about the base z axis with a +-25 % ramp, 1 s at 100 Hz, one configuration held.
Scenario turning_scenario(const std::string& sensors, double noise_rms_3d, long seed) {
  const std::string q = "[3.0842, 1.8029, -2.3796, 0.122577, 0.088341, 0.047921]";
  return parse_scenario_toml("name = \"turning\"\nsamples = 100\ndt = 0.01\nsensors = " + sensors +
                                 "\nnoise_rms_3d = " + std::to_string(noise_rms_3d) +
                                 "\nnoise_seed = " + std::to_string(seed) + "\n[path]\nwaypoints = [" + q + ", " + q +
                                 "]\n[[load]]\ntype = \"turning\"\nforce = [-0.290411, -0.0415855, 0.0]\n"
                                 "axis = [0.0, 0.0, 1.0]\nrate = 0.785398\nramp_amplitude = 0.25\nramp_period = 2.0\n",
                             "turning");
}

}  // namespace

TEST(NoiseLearner, StartsAtTheStartValuesAndLearnsEachSensorsNoise) {
  const ObserverOptions o;  // position_noise = 0, omega_F = 0: learned
  EXPECT_EQ(NoiseLearner(o, 2).position_noise(), Eigen::Vector2d::Constant(ObserverOptions::kStartPositionNoise));
  EXPECT_EQ(NoiseLearner(o, 2).omega_F(), ObserverOptions::kStartOmegaF);
  const NoiseLearner learned = fed_positions(o, 2000);
  EXPECT_NEAR(learned.position_noise()(0), 0.2e-3, 0.02e-3);
  EXPECT_NEAR(learned.position_noise()(1), 0.7e-3, 0.07e-3);
}

TEST(NoiseLearner, AGivenValueIsHeld) {
  ObserverOptions o;
  o.position_noise = 0.4e-3;
  o.omega_F = 0.05;
  NoiseLearner learner = fed_positions(o, 500);
  EXPECT_EQ(learner.position_noise(), Eigen::Vector2d::Constant(0.4e-3));
  learner.observe_process(1.0, 3, 0.01);
  EXPECT_EQ(learner.omega_F(), 0.05);
}

TEST(NoiseLearner, TheForceIntensityIsTheWalksAndHasAFloor) {
  const ObserverOptions o;
  NoiseLearner learner(o, 1);
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  const double omega = 0.01, dt = 0.01;
  for (int k = 0; k < 3000; ++k) {
    double step2 = 0.0;
    for (int c = 0; c < 6; ++c) step2 += std::pow(omega * std::sqrt(dt) * n01(rng), 2);
    learner.observe_process(step2, 6, dt);  // a walk seen exactly: P+ does not change
  }
  EXPECT_NEAR(learner.omega_F(), omega, 0.1 * omega);
  for (int k = 0; k < 3000; ++k) learner.observe_process(0.0, 6, dt);  // a force that never moves
  EXPECT_DOUBLE_EQ(learner.omega_F(), NoiseLearner::kOmegaFloor * ObserverOptions::kStartOmegaF);
  learner.reset();
  EXPECT_EQ(learner.omega_F(), ObserverOptions::kStartOmegaF);
}

// The iekf at its defaults on the contact log (Table 2 robot, onset and release) at 0.5 and
// 0.2 mm RMS 3-D noise: the tracker noise it learned by the end is the log's per coordinate
// (0.29 / 0.115 mm) within 15 %, and Estimate reports it.
TEST(NoiseLearner, TheIekfLearnsTheLogsNoiseLevel) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table2.toml");
  for (const double rms : {0.5e-3, 0.2e-3}) {
    Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/tracking_contact_noisy.toml"), "contact");
    sc.noise_rms_3d = rms;
    ObserverOptions given;
    given.position_noise = 0.3e-3;
    Estimator est(robot, {1.0}, {1.0}, ObserverOptions{}), told(robot, {1.0}, {1.0}, given);
    Estimate last, last_told;
    simulate(robot, sc, [&](const SimulatedSample& s) {
      last = est.update(s.t, s.q, s.measured);
      last_told = told.update(s.t, s.q, s.measured);
    });
    ASSERT_EQ(last.position_noise.size(), 1);
    const double per_coordinate = rms / std::sqrt(3.0);
    EXPECT_NEAR(last.position_noise(0), per_coordinate, 0.15 * per_coordinate) << rms;
    EXPECT_GT(last.omega_F, 0.0);
    EXPECT_EQ(last_told.position_noise(0), 0.3e-3);  // a given value is held
  }
}

TEST(NoiseLearner, BehindATurningForceTheIntensityIsNotLearnedFromTheStartUp) {
  // Table 2 robot, sensors at 0.5 and 1, 0.5 mm, a 0.29 N tip force turning at 45 deg/s with a
  // +-25 % ramp (the defaults study's turning profile). Learned from the first samples, where P+
  // falls from the initial prior, omega_F was at its floor by sample 10; the lag that followed was
  // learned as tracker noise (0.66 / 1.7 mm per coordinate for the log's 0.29) and the force came
  // back 21 % off.
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table2.toml");
  const Scenario sc = turning_scenario("[0.5, 1.0]", 0.5e-3, 295877275);
  Estimator est(robot, {1.0}, {0.5, 1.0}, ObserverOptions{});
  Estimate last;
  double error = 0.0, scale = 0.0, omega_at_10 = 0.0;
  int k = 0;
  simulate(robot, sc, [&](const SimulatedSample& s) {
    last = est.update(s.t, s.q, s.measured);
    if (k == 10) omega_at_10 = last.omega_F;
    if (k++ < 20) return;
    error += (last.forces.col(0) - s.true_force).norm();
    scale += s.true_force.norm();
  });
  EXPECT_GT(omega_at_10, 0.01);  // near its 0.02 start, not at the 0.001 floor
  const double per_coordinate = 0.5e-3 / std::sqrt(3.0);
  EXPECT_LT(last.position_noise.maxCoeff(), 2.0 * per_coordinate) << last.position_noise.transpose();
  EXPECT_LT(error / scale, 0.08);
}

TEST(NoiseLearner, TheSecondDifferencesDoNotCountTheLagAsNoise) {
  // Table 2 robot, one tip sensor, 0.25 mm, a 0.29 N tip force turning at 45 deg/s with a +-25 %
  // ramp (a defaults study task). From post-fit residuals the filter's lag behind the force was
  // learned as noise: 0.52 mm per coordinate for the log's 0.144, so the gain fell, the lag grew,
  // and the force came back 10 % off.
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table2.toml");
  const Scenario sc = turning_scenario("[1.0]", 0.25e-3, 12345);
  ObserverOptions residual;
  residual.noise_learning = NoiseLearning::Residual;
  Estimator est(robot, {1.0}, {1.0}, ObserverOptions{}), old(robot, {1.0}, {1.0}, residual);
  Estimate last, last_old;
  double error = 0.0, error_old = 0.0, scale = 0.0;
  int k = 0;
  simulate(robot, sc, [&](const SimulatedSample& s) {
    last = est.update(s.t, s.q, s.measured);
    last_old = old.update(s.t, s.q, s.measured);
    if (k++ < 20) return;
    error += (last.forces.col(0) - s.true_force).norm();
    error_old += (last_old.forces.col(0) - s.true_force).norm();
    scale += s.true_force.norm();
  });
  const double per_coordinate = 0.25e-3 / std::sqrt(3.0);
  EXPECT_NEAR(last.position_noise(0), per_coordinate, 0.25 * per_coordinate);
  EXPECT_GT(last_old.position_noise(0), 2.0 * per_coordinate);  // the lag, learned as noise
  EXPECT_LT(error / scale, 0.05);
  EXPECT_GT(error_old / scale, 2.0 * error / scale);
}
