// The iterated extended Kalman estimator (estimator/iekf.hpp): Cosserat truth from the shipped
// tracking scenarios -> Estimator -> scores against the truth (issue 10's targets, reduced
// runs), error bars, identifiability, dropouts.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "test_support.hpp"

using namespace ctrforce;

namespace {

struct Scores {
  double tip = 0, force = 0, lateral = 0;  // tip error (fraction of beta_1), force errors (fraction)
  std::vector<int> settle;                 // per onset, samples to stay within 30 % for 10 samples
  std::vector<double> left;                // per release, mean |F| 20-29 samples after / contact force
  Eigen::Vector3d coverage = Eigen::Vector3d::Zero();
};

std::vector<SimulatedSample> simulate_file(const std::string& name, long samples) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table2.toml");
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/" + name), name);
  if (samples > 0) sc.samples = samples;
  std::vector<SimulatedSample> sim;
  simulate(robot, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  return sim;
}

// Counted from sample 20 and outside the 10 samples after each onset or release (issue 10).
Scores score(const std::vector<SimulatedSample>& sim, const std::vector<Estimate>& est) {
  const std::size_t n = sim.size();
  std::vector<bool> use(n, true), on(n);
  for (std::size_t k = 0; k < n; ++k) on[k] = sim[k].true_force.norm() > 1e-12;
  std::vector<std::size_t> onsets, releases;
  for (std::size_t k = 1; k < n; ++k) {
    if (on[k] && !on[k - 1]) onsets.push_back(k);
    if (!on[k] && on[k - 1]) releases.push_back(k);
  }
  for (std::size_t k = 0; k < std::min<std::size_t>(20, n); ++k) use[k] = false;
  for (auto e : onsets)
    for (std::size_t j = e; j < std::min(n, e + 10); ++j) use[j] = false;
  for (auto e : releases)
    for (std::size_t j = e; j < std::min(n, e + 10); ++j) use[j] = false;
  Scores s;
  double f2 = 0, l2 = 0;
  int count = 0;
  Eigen::Vector3d held = Eigen::Vector3d::Zero();
  std::vector<double> err(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d F = est[k].forces.rowwise().sum(), Ft = sim[k].true_force, e = F - Ft;
    err[k] = e.norm();
    if (!use[k]) continue;
    const Eigen::Vector3d t = sim[k].truth.tip_rotation().col(2);
    const Eigen::Vector3d el = e - e.dot(t) * t, Fl = Ft - Ft.dot(t) * t;
    s.tip += (est[k].tip - sim[k].true_tip).norm() / sim[k].q.robot_length();
    s.force += e.norm();
    s.lateral += el.norm();
    f2 += Ft.squaredNorm();
    l2 += Fl.squaredNorm();
    for (int c = 0; c < 3; ++c) held(c) += std::abs(e(c)) <= std::sqrt(est[k].force_covariance(c, c)) ? 1 : 0;
    ++count;
  }
  s.tip /= count;
  s.force /= count * std::sqrt(f2 / count);
  s.lateral /= count * std::sqrt(l2 / count);
  s.coverage = held / count;
  for (auto k : onsets) {
    const double contact = sim[k].true_force.norm();
    std::size_t j = k;
    for (; j < n; ++j) {
      bool stays = true;
      for (std::size_t i = j; i < std::min(n, j + 10); ++i) stays = stays && err[i] <= 0.3 * contact;
      if (stays) break;
    }
    s.settle.push_back(static_cast<int>(j - k));
  }
  for (auto k : releases) {
    double left = 0;
    int m = 0;
    for (std::size_t j = k + 20; j < std::min(n, k + 30); ++j, ++m) left += est[j].forces.rowwise().sum().norm();
    s.left.push_back(left / std::max(1, m) / sim[k - 1].true_force.norm());
  }
  return s;
}

// `orientations`: pass the log's sensor orientations (if it has them).
std::vector<Estimate> run(const std::vector<SimulatedSample>& sim, ObserverOptions o, bool orientations = false) {
  const Robot robot = load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table2.toml");
  Estimator est(robot, {1.0}, {1.0}, o);
  std::vector<Estimate> out;
  for (const auto& s : sim)
    out.push_back(orientations ? est.update(s.t, s.q, s.measured, s.measured_orientations)
                               : est.update(s.t, s.q, s.measured));
  return out;
}

// Issue 10: the 1-sigma bounds hold the truth in 55-80 % of samples per component.
void expect_honest_error_bars(const Scores& s) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_GE(s.coverage(c), 0.55) << "component " << c;
    EXPECT_LE(s.coverage(c), 0.80) << "component " << c;
  }
}

// Told the noise and that the robot model is exact (these logs are simulated with the
// estimator's robot): the filter's own bands. At the defaults they also allow for 5 % model
// error (model_uncertainty) and hold the truth more often here (test_model_error.cpp: a robot
// that far off).
ObserverOptions noisy_options() {
  ObserverOptions o;
  o.position_noise = 0.5e-3 / std::sqrt(3.0);  // 0.5 mm RMS 3-D error = 0.29 mm per coordinate
  o.model_uncertainty = 0.0;
  return o;
}

}  // namespace

TEST(Iekf, IsTheDefaultMethod) { EXPECT_EQ(ObserverOptions{}.method, EstimatorMethod::Iekf); }

TEST(Iekf, ContactOnsetAndReleaseNoiseFree) {
  const auto sim = simulate_file("tracking_contact.toml", 300);
  ObserverOptions o;
  o.position_noise = 1e-5;  // a noise-free log: say so
  const Scores s = score(sim, run(sim, o));
  EXPECT_LE(s.tip, 0.001);
  EXPECT_LE(s.force, 0.05);
  ASSERT_EQ(s.settle.size(), 1u);
  EXPECT_LE(s.settle[0], 10);
  ASSERT_EQ(s.left.size(), 1u);
  EXPECT_LE(s.left[0], 0.10);
}

TEST(Iekf, ContactOnsetAndReleaseWithTrackerNoise) {
  const auto sim = simulate_file("tracking_contact_noisy.toml", 300);
  const Scores s = score(sim, run(sim, noisy_options()));
  EXPECT_LE(s.tip, 0.003);
  EXPECT_LE(s.lateral, 0.10);
  ASSERT_EQ(s.settle.size(), 1u);
  EXPECT_LE(s.settle[0], 10);
  ASSERT_EQ(s.left.size(), 1u);
  EXPECT_LE(s.left[0], 0.10);
  expect_honest_error_bars(s);
}

// Told the noise and omega_F = 0.02 (issue 10's setting). With omega_F learned (the default)
// the lateral error is lower (3.1 % of the lateral force over 400 samples, BENCHMARKS.md) but the
// coverage of this steadily turning force is 48-54 %: a walk model's bands lag a ramp (issue 25,
// item 3).
TEST(Iekf, TurningForceWithTrackerNoise) {
  const auto sim = simulate_file("tracking_turning_noisy.toml", 250);
  ObserverOptions o = noisy_options();
  o.omega_F = 0.02;
  const Scores s = score(sim, run(sim, o));
  EXPECT_LE(s.tip, 0.003);
  EXPECT_LE(s.lateral, 0.10);
  expect_honest_error_bars(s);
}

TEST(Iekf, CovarianceIsSymmetricPositiveDefiniteAndTheAxialForceIsTheWeakest) {
  const auto sim = simulate_file("tracking_turning.toml", 60);
  const auto est = run(sim, ObserverOptions{});
  for (const Estimate& e : est) {
    ASSERT_EQ(e.force_covariance.rows(), 3);
    EXPECT_LT((e.force_covariance - e.force_covariance.transpose()).norm(), 1e-12 * e.force_covariance.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(e.force_covariance).eigenvalues()(0), 0.0);
  }
  // An axial tip force barely bends the robot (paper sec. 5.5): the weakest direction of the
  // whitened force Jacobian is close to the tip tangent (31 deg here: the robot is curved, so
  // the weakest direction mixes in some bending).
  const Eigen::Vector3d t = sim.back().truth.tip_rotation().col(2);
  EXPECT_GT(std::abs(est.back().weakest_direction.dot(t)), 0.8) << est.back().weakest_direction.transpose();
  EXPECT_GT(est.back().weakest_singular_value, 0.0);
}

TEST(Iekf, DropoutsArePredictedThroughAndFlagged) {
  auto sim = simulate_file("tracking_wiener_noisy.toml", 80);
  for (std::size_t k = 40; k < 45; ++k) sim[k].measured.setConstant(std::numeric_limits<double>::quiet_NaN());
  const auto est = run(sim, noisy_options());
  for (std::size_t k = 0; k < est.size(); ++k) {
    EXPECT_EQ(est[k].status, k >= 40 && k < 45 ? SampleStatus::Predicted : SampleStatus::Ok) << k;
    EXPECT_TRUE(est[k].forces.allFinite() && est[k].tip.allFinite() && std::isfinite(est[k].residual)) << k;
  }
  // Without measurements the uncertainty grows; the first update after the gap shrinks it.
  EXPECT_GT(est[44].force_covariance.trace(), est[39].force_covariance.trace());
  EXPECT_LT(est[45].force_covariance.trace(), est[44].force_covariance.trace());
}

TEST(Iekf, TheTipCoilsAxisSharpensTheLateralForce) {
  const auto sim = simulate_file("tracking_turning_6dof_noisy.toml", 250);
  ObserverOptions o = noisy_options();
  o.orientation_noise = 0.008726646259971648 / std::sqrt(3.0);  // 0.5 deg RMS rotation error
  const Scores positions = score(sim, run(sim, o));
  const Scores both = score(sim, run(sim, o, true));
  EXPECT_LT(both.lateral, 0.8 * positions.lateral) << positions.lateral << " -> " << both.lateral;
  EXPECT_LE(both.tip, 0.003);
  expect_honest_error_bars(both);
  // orientation_noise = 0 ignores them: the positions-only estimate exactly.
  o.orientation_noise = 0.0;
  const auto ignored = run(sim, o, true), plain = run(sim, noisy_options());
  EXPECT_EQ(ignored.back().forces, plain.back().forces);
}

// A sample where no step reaches an equilibrium holds the estimate, is flagged, and the log goes
// on. Starved of fixed-point sweeps (2 per evaluation), the PCS model finds no equilibrium at
// many of the contact log's samples.
TEST(Iekf, ASampleWithoutEquilibriumHoldsTheEstimateAndTheLogGoesOn) {
  const auto sim = simulate_file("tracking_contact_noisy.toml", 160);
  const Robot robot = load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table2.toml");
  PcsOptions starved;
  starved.max_fixed_point_iterations = 2;
  Estimator est(robot, {1.0}, {1.0}, noisy_options(), starved);
  int held = 0, ok = 0;
  Estimate previous;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const Estimate e = est.update(sim[k].t, sim[k].q, sim[k].measured);
    ASSERT_TRUE(e.forces.allFinite() && e.tip.allFinite() && std::isfinite(e.residual)) << k;
    if (e.status == SampleStatus::NoEquilibrium) {
      ++held;
      EXPECT_EQ(e.forces, previous.forces) << k;
    } else {
      EXPECT_EQ(e.status, SampleStatus::Ok) << k;
      ++ok;
    }
    previous = e;
  }
  EXPECT_GT(held, 0);
  EXPECT_GT(ok, 0);
}

// Issue 25: the force scale prior pulls nothing the data determine toward zero. A 0.39 N hung
// weight on the Table 1 robot (Table 3 path 1, 40 g), 0.5 mm tracker noise, the right robot and
// the estimator at its defaults: the full F = 0 prior at every sample gave the last-half mean
// 0.27 N (-31 %); the error here is the noise's and the tracker's, a few percent.
TEST(Iekf, ALargeForceTheSensorsSeeComesBackUnbiased) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table1.toml");
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/experiment_path1_40g.toml"), "path 1");
  sc.noise_rms_3d = 0.5e-3;
  sc.noise_seed = 140;
  sc.waypoints = {sc.waypoints.front(), sc.path()[119].q()};
  std::vector<SimulatedSample> sim;
  simulate(robot, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  Estimator est(robot, {1.0}, {1.0}, ObserverOptions{});
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), truth = Eigen::Vector3d::Zero();
  int count = 0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const Estimate e = est.update(sim[k].t, sim[k].q, sim[k].measured);
    if (2 * k < sim.size()) continue;
    mean += e.forces.col(0);
    truth += sim[k].true_force;
    ++count;
  }
  mean /= count;
  truth /= count;
  ASSERT_GT(truth.norm(), 0.35);
  EXPECT_LT((mean - truth).norm(), 0.05 * truth.norm()) << mean.transpose() << " for " << truth.transpose();
}

// Two configurations of studies/accuracy_table2.toml where one tip sensor, told a small tracker
// noise (10 um: the log is noise-free), walked onto another branch at the first sample: the
// iteration's trust region scaled the Gauss-Newton step down, which then moved almost only the
// axial force the sensor barely sees, to -0.12 N, with an 80 mm misfit reported as ok. Damped
// instead (solver/damped_step.hpp), the lateral force is found and the misfit is the model's.
TEST(Iekf, ATrackerTheEstimatorIsToldIsPreciseDoesNotLeadItOntoAnotherBranch) {
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot robot = load_robot(root + "/robots/paper_table2.toml");
  struct Case {
    const char* q;
    Eigen::Vector3d force;
  };
  for (const Case& c : {Case{"2.9006776961820657, 1.4123968530700362, 0.25903597303685366, 0.1276891204045371, "
                             "0.05803260043875635, 0.049248135330403314",
                             {0.017215911470128097, 0.009463013149074204, 0.0}},
                        Case{"-2.8928232726643004, 0.17963163885845734, -0.2555001831838615, 0.10623495791498756, "
                             "0.08206640845696875, 0.04631582096201642",
                             {0.03707086369897438, -0.03261153273909763, 0.0}}}) {
    std::ostringstream toml;
    toml << "samples = 30\ndt = 0.01\nsensors = [1.0]\n[path]\nwaypoints = [[" << c.q << "], [" << c.q
         << "]]\n[[load]]\ntype = \"tip\"\nforce = [" << c.force(0) << ", " << c.force(1) << ", 0.0]\n";
    std::vector<SimulatedSample> sim;
    simulate(robot, parse_scenario_toml(toml.str(), "study task"), [&](const SimulatedSample& s) { sim.push_back(s); });
    ObserverOptions o;
    o.position_noise = 1e-5;
    Estimator est(robot, {1.0}, {1.0}, o);
    for (const auto& s : sim) {
      const Estimate e = est.update(s.t, s.q, s.measured);
      EXPECT_LT(e.residual, 1e-4) << "sample " << s.t;
      EXPECT_LT((e.forces.col(0) - c.force).norm(), 0.05 * c.force.norm())
          << e.forces.col(0).transpose() << " for " << c.force.transpose();
    }
  }
}
