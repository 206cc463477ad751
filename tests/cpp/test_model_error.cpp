// The error bars' allowance for model error (estimator/model_error.hpp): its sensitivities
// obey the rods' scaling law (stiffer tubes everywhere need proportionally larger forces for
// the same shape), and in the iekf the bars hold the truth of a robot whose precurvatures are
// 5 % off, where without the allowance they do not, also once the learned noise has fallen
// far below its start.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/estimator/model_error.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/simulate.hpp"

using namespace ctrforce;

namespace {

const std::string kRoot = CTRFORCE_SOURCE_DIR;

// Per force component, the share of the samples after the first 15 whose error is within 1 sigma,
// for the Table 1 robot estimated with the nominal model on a log of a robot whose precurvatures
// are `scale` times the nominal (experiment path 1, 20 g, 0.5 mm; 361 samples: the estimate's
// error is correlated over the random walk's averaging window, a shorter log gives few samples of it).
// `width`: the mean over those samples of the 1-sigma band's norm over the true force's.
Eigen::Vector3d coverage_with_mismatch(double scale, const ObserverOptions& options, double* width = nullptr) {
  const Robot robot = load_robot(kRoot + "/robots/paper_table1.toml");
  Robot truth = robot;
  for (Tube& t : truth.tubes) t.precurvature *= scale;
  Scenario sc = parse_scenario_toml(read_text_file(kRoot + "/scenarios/experiment_path1_20g.toml"), "path 1");
  sc.noise_rms_3d = 0.5e-3;
  sc.noise_seed = 125;
  std::vector<SimulatedSample> sim;
  simulate(truth, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  Estimator est(robot, {1.0}, {1.0}, options);
  Eigen::Vector3d inside = Eigen::Vector3d::Zero();
  int count = 0;
  double widths = 0.0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const Estimate e = est.update(sim[k].t, sim[k].q, sim[k].measured);
    if (k < 15) continue;
    const Eigen::Vector3d sd = e.force_covariance.diagonal().cwiseSqrt();
    inside += ((e.forces.col(0) - sim[k].true_force).cwiseAbs().array() <= sd.array()).cast<double>().matrix();
    widths += sd.norm() / sim[k].true_force.norm();
    ++count;
  }
  if (width) *width = widths / count;
  return inside / count;
}

}  // namespace

TEST(ModelError, StiffnessOfEveryTubeScalesTheFittedForce) {
  // u = K^-1 m + u*: stiffnesses and forces scaled together leave the shape, so the fit of a
  // robot 1 % stiffer everywhere is the force 1 % larger (the precurvatures unchanged).
  const Robot robot = load_robot(kRoot + "/robots/paper_table1.toml");
  const Scenario sc = parse_scenario_toml(read_text_file(kRoot + "/scenarios/experiment_path1_20g.toml"), "path 1");
  const PcsModel model(robot, {1.0}, {0.5, 1.0});
  const Actuation q = sc.path()[60];
  const Eigen::Matrix3Xd F = Eigen::Vector3d(0.05, -0.15, 0.03);
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(robot.tube_count());
  const PcsState st = model.solve(q, F, tau, false);
  SensorReadings y;
  y.positions = st.sensor_points;
  const WhitenedResidual residual(y, 1e-3, 0.0);
  const ReducedLinearisation lin =
      ReducedLinearisation::from(model.tangents(q, F, tau, st.force_points), st, residual, 1);
  const ModelError error(model, 0.05);
  ASSERT_EQ(error.parameters(),
            (std::vector<std::string>{"precurvature_1", "stiffness_1", "precurvature_2", "stiffness_2"}));
  const Eigen::MatrixXd G = error.sensitivity(q, F, tau, st, residual, lin, Eigen::Matrix3d::Zero(), nullptr, 1e-12);
  const Eigen::Vector3d all_stiffer = G.col(1) + G.col(3);
  EXPECT_LT((all_stiffer - F).norm(), 0.02 * F.norm()) << all_stiffer.transpose() << " for " << F.transpose();
  // The precurvatures move the fit too, and the covariance is G Sigma G^T.
  EXPECT_GT(G.col(0).norm(), 0.01 * F.norm());
  const Eigen::MatrixXd C = error.covariance(G);
  EXPECT_TRUE(C.isApprox(C.transpose()));
  EXPECT_GT(C.diagonal().minCoeff(), 0.0);
  EXPECT_FALSE(ModelError(model, 0.0).active());
}

TEST(ModelError, TheIekfsBarsHoldTheTruthOfARobotFivePercentOff) {
  double width = 0.0;
  const Eigen::Vector3d held = coverage_with_mismatch(1.05, ObserverOptions{}, &width);
  ObserverOptions exact;
  exact.model_uncertainty = 0.0;
  const Eigen::Vector3d without = coverage_with_mismatch(1.05, exact);
  EXPECT_GE(held.minCoeff(), 0.55) << held.transpose();
  // Not by bars that say nothing: the allowance holds 5 % of every stiffness too (this log's are
  // exact), so the bars are wider than the bias, but a small fraction of the weight.
  EXPECT_LT(width, 0.12) << held.transpose() << ", width " << width;
  EXPECT_LT(without.mean(), 0.5) << without.transpose();
}

TEST(ModelError, TheAllowanceIsMadeAgainAsTheLearnedNoiseFalls) {
  // Table 2 robot, one tip sensor, a 50 mN oblique tip load, precurvatures 5 % above the given
  // robot, 0.1 mm tracker noise that the iekf learns from its 1 mm start. The fit's bias lies
  // along the tip axis, which the force prior held at the start's whitening: an allowance made
  // there was a fifth of the bias (5 sigma), made with the learned noise it is about one sigma.
  const Robot robot = load_robot(kRoot + "/robots/paper_table2.toml");
  Robot truth = robot;
  for (Tube& t : truth.tubes) t.precurvature *= 1.05;
  const std::string q = "[-2.1318, -3.1396, -1.7807, 0.13680, 0.05010, 0.02983]";
  const Scenario sc = parse_scenario_toml(
      "name = \"allowance\"\nsamples = 150\ndt = 0.01\nsensors = [1.0]\n"
      "noise_rms_3d = 1e-4\nnoise_seed = 7\n[path]\nwaypoints = [" +
          q + ", " + q +
          "]\n[[load]]\ntype = \"tip\"\n"
          "force = [0.02723, 0.02215, 0.03510]\n",
      "allowance");
  std::vector<SimulatedSample> sim;
  simulate(truth, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  Estimator est(robot, {1.0}, {1.0}, ObserverOptions{});
  Eigen::Vector3d worst = Eigen::Vector3d::Zero();  // the largest |error| / sigma after 0.5 s
  double noise = 0.0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const Estimate e = est.update(sim[k].t, sim[k].q, sim[k].measured);
    if (k < 50) continue;
    const Eigen::Vector3d sd = e.force_covariance.diagonal().cwiseSqrt();
    worst = worst.cwiseMax(((e.forces.col(0) - sim[k].true_force).cwiseAbs().array() / sd.array()).matrix());
    noise = e.position_noise(0);
  }
  EXPECT_LT(noise, 0.2e-3);  // learned: far below the 1 mm start
  EXPECT_LT(worst.maxCoeff(), 1.6) << worst.transpose();
}
