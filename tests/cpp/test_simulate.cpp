// Scenarios, simulated logs and the built-in demo (issue 4).
#include <algorithm>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "ctrforce/simulation/workspace_sweep.hpp"
#include "test_support.hpp"

using namespace ctrforce;

namespace {
std::string scenario_error(const std::string& text) {
  try {
    const Scenario sc = parse_scenario_toml(text, "s.toml");
    sc.validate(ctrforce::test::table2_robot(), "s.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
const char* kPath = "[path]\nwaypoints = [[0.1, 0, 0, 0.2, 0.12, 0.06], [0.2, 0, 0, 0.21, 0.12, 0.06]]\n";
}  // namespace

TEST(Scenario, ParsesAndReportsErrors) {
  const std::string p = kPath;
  EXPECT_EQ(scenario_error("samples = 10\n" + p), "<no error>");
  EXPECT_EQ(scenario_error("sample = 10\n" + p), "s.toml:1: unknown key 'sample'");
  EXPECT_EQ(scenario_error(p + "[[load]]\ntype = \"push\"\n"),
            "s.toml: load 1: unknown type 'push' (tip, wiener, sinusoid, ramp, contact, turning, distributed, "
            "moving_distributed, mass, point_contact)");
  EXPECT_EQ(scenario_error(p + "[[load]]\ntype = \"tip\"\nforce = [0, 1]\n"),
            "s.toml: load 1: key 'force' needs 3 values, got 2");
  EXPECT_EQ(scenario_error(p + "[[load]]\ntype = \"tip\"\nfroce = [0, 1, 0]\n"),
            "s.toml: load 1: key 'froce' does not apply to load type 'tip'");
  EXPECT_EQ(scenario_error("[path]\nwaypoints = [[0.1, 0, 0, 0.2, 0.12, 0.06]]\n"),
            "s.toml: path needs at least 2 waypoints");
  EXPECT_EQ(scenario_error("[path]\nwaypoints = [[0.1, 0, 0, 0.2, 0.12], [0, 0, 0, 0.2, 0.1, 0.05]]\n"),
            "s.toml: waypoint 1 has 5 values, expected 6 (alpha_1..alpha_n, beta_1..beta_n)");
  EXPECT_EQ(scenario_error("[path]\nwaypoints = [[0, 0, 0, 0.2, 0.12, 0.06], [0, 0, 0, 0.2, 0.13, 0.14]]\n"),
            "s.toml: waypoint 2: beta_3 = 0.14 exceeds the length of tube 3 (0.135 m)");
  EXPECT_EQ(scenario_error("sensors = [1.5]\n" + p), "s.toml: sensor fraction 1.5 must be in (0, 1]");
}

TEST(Scenario, RangesAreCheckedBeforeAnythingIsAllocated) {
  const std::string p = kPath;
  EXPECT_EQ(scenario_error("noise_rms_3d = 1e308\n" + p), "s.toml: noise_rms_3d = 1e+308 m must be in [0, 1]");
  EXPECT_EQ(scenario_error("noise_rms = 1e-3\n" + p),
            "s.toml:1: key 'noise_rms' is now 'noise_rms_3d' (the 3-D RMS of the error per sensor)");
  EXPECT_EQ(scenario_error("dt = 1e308\n" + p), "s.toml: dt = 1e+308 s must be in (0, 3600]");
  EXPECT_EQ(scenario_error(p + "step = [1e-300, 0, 0, 0, 0, 0]\n"),
            "s.toml: step gives 1e+299 samples from the first waypoint to the second (at most 10000000)");
}

TEST(Scenario, PerSampleStepsLikeThePapersTable3) {
  Scenario sc;
  Eigen::VectorXd a(6), b(6), st(6);
  a << 0, 0, 0, 0.10, 0.06, 0.03;
  b << 1.0, 0.5, 0, 0.12, 0.06, 0.03;
  st << 0.1, 0.1, 0, 0.005, 0, 0;
  sc.waypoints = {a, b};
  sc.step = st;
  const auto path = sc.path();
  ASSERT_EQ(path.size(), 11u);  // alpha_1 needs 10 steps; the others stop at their end values
  EXPECT_NEAR(path.back().alpha(0), 1.0, 1e-12);
  EXPECT_NEAR(path[6].alpha(1), 0.5, 1e-12);
  EXPECT_NEAR(path.back().beta(0), 0.12, 1e-12);
}

// noise_rms_3d is the 3-D RMS error per sensor (the scenario format), not a per-coordinate sigma:
// over 600 samples of two sensors the 3-D RMS comes back within 5 % of it (its sampling error
// is about 1.2 %), where the per-coordinate reading would give sqrt(3) times as much.
TEST(Simulate, NoiseRmsIsTheThreeDimensionalRmsPerSensor) {
  const Scenario sc = parse_scenario_toml(
      std::string("samples = 600\nnoise_rms_3d = 0.5e-3\nnoise_seed = 11\nsensors = [0.5, 1.0]\n") + kPath, "s.toml");
  double squares = 0.0;
  long count = 0;
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) {
    squares += (s.measured - s.true_sensors).colwise().squaredNorm().sum();
    count += s.measured.cols();
  });
  ASSERT_EQ(count, 1200);
  EXPECT_NEAR(std::sqrt(squares / count), 0.5e-3, 0.05 * 0.5e-3);
}

TEST(Simulate, GroundTruthAndSeededNoise) {
  Scenario sc = parse_scenario_toml(
      std::string("samples = 5\nnoise_rms_3d = 0.5e-3\nnoise_seed = 3\nsensors = [0.5, 1.0]\n") + kPath +
          "[[load]]\ntype = \"wiener\"\nforce = [0, 0.01, 0]\nsigma = 0.01\nseed = 9\n"
          "[[load]]\ntype = \"distributed\"\nper_length = [0, 0, -0.1]\n",
      "s.toml");
  std::vector<SimulatedSample> a, b;
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) { a.push_back(s); });
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) { b.push_back(s); });
  ASSERT_EQ(a.size(), 5u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].measured, b[k].measured);  // seeded
    EXPECT_TRUE(a[k].true_sensors.col(1).isApprox(a[k].true_tip, 1e-12));
    const double noise = (a[k].measured - a[k].true_sensors).norm();
    EXPECT_GT(noise, 0.0);
    EXPECT_LT(noise, 5e-3);
    // resultant = Wiener tip force + distributed [0, 0, -0.1] N/m over the exterior
    ASSERT_EQ(a[k].loads.point_forces.size(), 1u);
    EXPECT_NEAR(a[k].true_force.z() - a[k].loads.point_forces[0].force_world.z(), -0.1 * a[k].q.robot_length(), 1e-12);
  }
  EXPECT_EQ(a[0].true_force.y(), 0.01);  // W(0) = 0
  EXPECT_NE(a[4].true_force.y(), 0.01);
  std::ostringstream os;
  write_simulated_header(os, 3, 2);
  write_simulated_row(os, a[0]);
  EXPECT_EQ(os.str().substr(0, 58), "t,alpha_1,alpha_2,alpha_3,beta_1,beta_2,beta_3,x_1,y_1,z_1");
}

TEST(Simulate, OrientationsAreTheInnerTubesFrameAtTheSensor) {
  Scenario sc = parse_scenario_toml(std::string("samples = 3\nsensors = [0.5, 1.0]\norientations = true\n") + kPath +
                                        "[[load]]\ntype = \"tip\"\nforce = [0, 0.02, 0]\n",
                                    "s.toml");
  std::vector<SimulatedSample> a;
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) { a.push_back(s); });
  for (const SimulatedSample& s : a) {
    ASSERT_EQ(s.measured_orientations.cols(), 2);
    const Eigen::Vector4d q = s.measured_orientations.col(1);
    EXPECT_GE(q(0), 0.0);
    const Eigen::Matrix3d R = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).toRotationMatrix();
    EXPECT_LT((R - s.truth.tip_rotation()).norm(), 1e-7);  // the integrated R is orthonormal to ~1e-8
    // The coil axis is the backbone tangent (what a 5-DOF coil measures).
    const Eigen::Matrix3Xd axes = axes_from_quaternions(s.measured_orientations, "test");
    EXPECT_LT((axes.col(1) - s.truth.rotation.back().col(2)).norm(), 1e-7);
    EXPECT_NEAR(axes.col(0).norm(), 1.0, 1e-12);
  }
  std::ostringstream os;
  const auto columns = simulated_columns(3, 2, true);
  columns.write_header(os);
  EXPECT_NE(os.str().find("x_2,y_2,z_2,qw_1,qx_1,qy_1,qz_1,qw_2"), std::string::npos) << os.str();
  // The one-call writers agree: the header has a name for every field of the row.
  std::ostringstream head, row;
  write_simulated_header(head, 3, 2, true);
  write_simulated_row(row, a[0]);
  const auto fields = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  EXPECT_EQ(head.str(), os.str());
  EXPECT_EQ(fields(head.str()), fields(row.str())) << head.str() << row.str();
  // Noise: RMS rotation angle as asked (many draws on one sample's two sensors).
  sc.orientation_noise_rms_3d = 0.01;
  sc.samples = 40;
  double sum2 = 0.0;
  int count = 0;
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) {
    const Eigen::Vector4d q = s.measured_orientations.col(1);  // the tip coil
    const Eigen::Matrix3d R = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).toRotationMatrix();
    sum2 += std::pow(Eigen::AngleAxisd(R * s.truth.tip_rotation().transpose()).angle(), 2);
    ++count;
  });
  EXPECT_NEAR(std::sqrt(sum2 / count), 0.01, 0.004);
  EXPECT_EQ(scenario_error("orientation_noise_rms_3d = 0.01\n" + std::string(kPath)),
            "s.toml: orientation_noise_rms_3d needs orientations = true");
}

TEST(Simulate, MovingDistributedLoadSlidesAlongTheBackbone) {
  const Scenario sc = parse_scenario_toml(std::string("samples = 5\n") + kPath +
                                              "[[load]]\ntype = \"moving_distributed\"\nper_length = [0, 0.1, 0]\n"
                                              "width = 0.2\nfrom = 0.05\nto = 0.9\n",
                                          "s.toml");
  const LoadSample first{0.0, 0, 5, 0.01, 0.2}, last{0.04, 4, 5, 0.01, 0.2};
  LoadState state;
  Loads l0, l4;
  const Eigen::Vector3d f0 = apply_load(sc.loads[0], first, state, l0), f4 = apply_load(sc.loads[0], last, state, l4);
  ASSERT_EQ(l0.distributed_forces.size(), 1u);
  EXPECT_NEAR(l0.distributed_forces[0].s_begin, 0.0, 1e-15);  // clipped at the base
  EXPECT_NEAR(l0.distributed_forces[0].s_end, 0.15 * 0.2, 1e-15);
  EXPECT_NEAR(l4.distributed_forces[0].s_begin, 0.8 * 0.2, 1e-15);
  EXPECT_NEAR(l4.distributed_forces[0].s_end, 1.0 * 0.2, 1e-15);
  EXPECT_NEAR(f0.y(), 0.1 * 0.15 * 0.2, 1e-15);
  EXPECT_NEAR(f4.y(), 0.1 * 0.2 * 0.2, 1e-15);
  EXPECT_EQ(scenario_error(std::string(kPath) + "[[load]]\ntype = \"moving_distributed\"\nwidth = 0\n"),
            "s.toml: load 1: need 0 < width <= 1 (fraction of beta_1)");
}

TEST(Simulate, HungMassIsItsWeightAtTheTip) {
  Scenario sc =
      parse_scenario_toml(std::string("samples = 2\n") + kPath + "[[load]]\ntype = \"mass\"\nmass = 0.002\n", "s.toml");
  simulate(ctrforce::test::table2_robot(), sc, [&](const SimulatedSample& s) {
    ASSERT_EQ(s.loads.point_forces.size(), 1u);
    EXPECT_DOUBLE_EQ(s.loads.point_forces[0].s, s.q.robot_length());
    EXPECT_TRUE(s.true_force.isApprox(Eigen::Vector3d(-0.002 * 9.81, 0, 0)));
  });
}

TEST(Paper, BuiltInRobotMatchesTheShippedFile) {
  const Robot a = paper_table2_robot();
  const Robot b = load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table2.toml");
  ASSERT_EQ(a.tube_count(), b.tube_count());
  for (int i = 0; i < a.tube_count(); ++i) {
    EXPECT_EQ(a.tubes[i].outer_diameter, b.tubes[i].outer_diameter);
    EXPECT_EQ(a.tubes[i].inner_diameter, b.tubes[i].inner_diameter);
    EXPECT_EQ(a.tubes[i].length(), b.tubes[i].length());
    EXPECT_EQ(a.tubes[i].curved_length, b.tubes[i].curved_length);
    EXPECT_EQ(a.tubes[i].precurvature, b.tubes[i].precurvature);
    EXPECT_EQ(a.tubes[i].shear_modulus, b.tubes[i].shear_modulus);
    EXPECT_EQ(a.tubes[i].youngs_modulus, b.tubes[i].youngs_modulus);
    EXPECT_EQ(a.tubes[i].straight_length, b.tubes[i].straight_length);
  }
  EXPECT_EQ(a.sensor_fractions, b.sensor_fractions);
  EXPECT_EQ(a.name, b.name);
}

TEST(ShippedScenarios, LoadValidateAndStartSimulating) {
  namespace fs = std::filesystem;
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot table1 = load_robot(root + "/robots/paper_table1.toml");
  const Robot table2 = load_robot(root + "/robots/paper_table2.toml");
  int count = 0;
  for (const auto& entry : fs::directory_iterator(root + "/scenarios")) {
    if (entry.path().extension() != ".toml") continue;
    const std::string path = entry.path().string();
    Scenario sc = parse_scenario_toml(read_text_file(path), path);
    const Robot& robot = entry.path().filename().string().rfind("experiment", 0) == 0 ? table1 : table2;
    sc.validate(robot, path);
    EXPECT_FALSE(sc.name.empty()) << path;
    EXPECT_GE(sc.path().size(), 100u) << path;
    // The first samples simulate (the whole paths run in the report).
    const std::vector<Actuation> full = sc.path();
    sc.waypoints = {full[0].q(), full[2].q()};
    sc.step.resize(0);
    sc.samples = 3;
    int n = 0;
    simulate(robot, sc, [&](const SimulatedSample& s) {
      EXPECT_TRUE(s.truth.converged()) << path;
      ++n;
    });
    EXPECT_EQ(n, 3) << path;
    ++count;
  }
  EXPECT_EQ(count, 28);
}

TEST(Paper, BuiltInScenarioMatchesTheShippedFile) {
  const Scenario a = parse_scenario_toml(paper_constant_tip_scenario_toml(), "<built-in>");
  const std::string path = std::string(CTRFORCE_SOURCE_DIR) + "/scenarios/paper_constant_tip.toml";
  const Scenario b = parse_scenario_toml(read_text_file(path), path);
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.dt, b.dt);
  EXPECT_EQ(a.sensors, b.sensors);
  ASSERT_EQ(a.waypoints.size(), b.waypoints.size());
  for (std::size_t k = 0; k < a.waypoints.size(); ++k) EXPECT_EQ(a.waypoints[k], b.waypoints[k]);
  ASSERT_EQ(a.loads.size(), 1u);
  ASSERT_EQ(b.loads.size(), 1u);
  ASSERT_TRUE(std::holds_alternative<TipLoad>(a.loads[0]));
  ASSERT_TRUE(std::holds_alternative<TipLoad>(b.loads[0]));
  EXPECT_EQ(std::get<TipLoad>(a.loads[0]).force, std::get<TipLoad>(b.loads[0]).force);
}

namespace {

/// The base rotation psi(0) at which the untwisted branch of the torsion BVP folds: psi(0) as
/// a function of the tip twist psi_L (RK4 from the tip, psi'(L) = 0), maximised over psi_L.
double torsion_fold(double c, double L) {
  auto base_of = [&](double psi_L) {
    double y = psi_L, v = 0.0;  // psi, psi' going from s = L to 0 (t = L - s: y_t = -v, v_t = -c sin y)
    const int N = 2000;
    const double h = L / N;
    for (int k = 0; k < N; ++k) {
      auto f = [&](double yy, double vv) { return std::pair<double, double>(-vv, -c * std::sin(yy)); };
      auto [a1, b1] = f(y, v);
      auto [a2, b2] = f(y + 0.5 * h * a1, v + 0.5 * h * b1);
      auto [a3, b3] = f(y + 0.5 * h * a2, v + 0.5 * h * b2);
      auto [a4, b4] = f(y + h * a3, v + h * b3);
      y += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      v += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
    }
    return y;
  };
  double best = 0.0, at = 0.0;
  for (double psi_L = 0.0; psi_L < kPi; psi_L += 1e-3)
    if (base_of(psi_L) > best) best = base_of(at = psi_L);
  for (double psi_L = at - 1e-3; psi_L < at + 1e-3; psi_L += 1e-5) best = std::max(best, base_of(psi_L));
  return best;
}

std::vector<SimulatedSample> run(const Robot& r, const Scenario& sc) {
  std::vector<SimulatedSample> sim;
  simulate(r, sc, [&](const SimulatedSample& s) { sim.push_back(s); });
  return sim;
}

}  // namespace

TEST(Simulate, TorsionalSnapIsWhereTheTwoTubeTorsionBvpFolds) {
  // Rotating the inner tube of a pair with lambda = 2 > pi/2 once around: the untwisted branch
  // folds at psi(0) = psi* (the torsion BVP, solved independently here) and the robot snaps.
  const double L = 0.1;
  double c = 0;
  const Robot r = test::torsion_pair(2.0, L, &c);
  const double fold = torsion_fold(c, L);
  Scenario sc = parse_scenario_toml(
      "samples = 200\n[path]\nwaypoints = [[0, 0, 0.1, 0.1], [6.283185307179586, 0, 0.1, 0.1]]\n", "rotate.toml");
  const auto sim = run(r, sc);
  std::vector<std::size_t> snaps;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    EXPECT_TRUE(sim[k].truth.stability.stable) << "sample " << k;
    if (sim[k].snapped) snaps.push_back(k);
  }
  ASSERT_EQ(snaps.size(), 1u);
  const std::size_t k = snaps[0];
  EXPECT_LE(sim[k - 1].q.alpha(0), fold);
  EXPECT_GT(sim[k].q.alpha(0), fold) << "fold at psi(0) = " << fold;
  EXPECT_LT(sim[k - 1].truth.stability.margin, 0.2);  // the margin warned before the fold
  EXPECT_GT(sim[k].tip_jump_m, 0.01);
  EXPECT_GT(sim[k].snap_energy_released_j, 0.0);
  EXPECT_LT(sim[k + 1].tip_jump_m, 3e-3);  // then smooth again, on the new branch
  // Below the bifurcation (lambda = 1.2) the same rotation never snaps.
  const auto calm = run(test::torsion_pair(1.2, L, &c), sc);
  for (const auto& s : calm) EXPECT_FALSE(s.snapped);
}

TEST(Simulate, NoFalseSnapOnTheFirstSteps) {
  // Unloaded, 5 samples, the tip moving evenly: nothing snaps (sample 2 used to be flagged).
  const std::string root = CTRFORCE_SOURCE_DIR;
  const Robot r = load_robot(root + "/robots/paper_table1.toml");
  Scenario sc =
      parse_scenario_toml("samples = 5\n[path]\nwaypoints = [[0, 0, 0.095, 0.055], [1.0, 0.3, 0.125, 0.06]]\n", "s");
  const auto sim = run(r, sc);
  for (std::size_t k = 1; k < sim.size(); ++k) {
    EXPECT_FALSE(sim[k].snapped) << "sample " << k + 1;
    EXPECT_NEAR(sim[k].tip_jump_m, sim[1].tip_jump_m, 0.5 * sim[1].tip_jump_m);
  }
}

TEST(Simulate, HeavyWeightIsSimulatedOnStableEquilibriaOnly) {
  // The issue's case: Table 1 with both precurvatures +5 %, 20 g along -x. The planar start
  // (what a zero-guess shooting finds) is unstable; the simulation starts on a twisted stable
  // equilibrium and every sample's truth is stable.
  const std::string root = CTRFORCE_SOURCE_DIR;
  Robot r = load_robot(root + "/robots/paper_table1.toml");
  for (auto& t : r.tubes) t.precurvature *= 1.05;
  Scenario sc = parse_scenario_toml(read_text_file(root + "/scenarios/experiment_path1_20g.toml"), "path 1, 20 g");
  sc.step.resize(0);
  sc.samples = 150;
  sc.waypoints = {sc.waypoints[0], (Eigen::VectorXd(4) << kPi, kPi / 4, 0.125, 0.060).finished()};
  const auto sim = run(r, sc);
  ASSERT_EQ(sim.size(), 150u);
  EXPECT_GT(std::abs(sim[0].true_tip.y()), 5e-3) << "twisted, not the planar state";
  for (const auto& s : sim) {
    EXPECT_TRUE(s.truth.stability.stable);
    EXPECT_GT(s.truth.stability.margin, 0.0);
  }
  // The unstable planar equilibrium is still there for whoever asks for it.
  CosseratOptions any;
  any.stable_branch = false;
  const CosseratResult planar = CosseratSolver(r, any).solve(sim[0].q, sim[0].loads);
  EXPECT_NEAR(planar.tip_position().y(), 0.0, 1e-9);
  EXPECT_FALSE(planar.stability.stable);
}

// The workspace sweep (simulation/workspace_sweep.hpp): each configuration on its own, in the
// tracker's frame and units, with the simulator's noise.
TEST(WorkspaceSweep, TrackedPointsInTheTrackersFrameWithTheSimulatorsNoise) {
  const Robot robot = ctrforce::testing::paper_table2_robot();
  Eigen::MatrixXd q(2, 6);
  q << 0.3, -0.5, 1.0, 0.2, 0.12, 0.06, -1.2, 0.4, 0.0, 0.205, 0.13, 0.065;
  WorkspaceSweepOptions o;
  o.sensors = {0.5, 1.0};
  o.frame.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.frame.translation = Eigen::Vector3d(10, -5, 2);  // mm
  o.frame.units = "mm";
  o.frame.metres_per_unit = 1e-3;
  o.frame.alpha_offset_rad = Eigen::Vector3d(0.1, 0, 0);
  const WorkspaceSweep w = simulate_sweep(robot, q, o, {});
  CosseratSolver solver(robot);
  for (int j = 0; j < 2; ++j) {
    const Actuation a = Actuation::from_q(q.row(j).transpose(), 3);
    const CosseratResult res = solver.solve(a, Loads{});
    const Eigen::Matrix3Xd P =
        tracked_points(res.s, res.position, res.rotation, res.twist.row(0).transpose(), a.robot_length(), o.sensors)
            .positions;
    const Eigen::Matrix3Xd log = o.frame.positions_to_log(P);
    for (int k = 0; k < 2; ++k)
      EXPECT_LT((w.truth.row(j).segment<3>(3 * k).transpose() - log.col(k)).norm(), 1e-6) << j << " " << k;  // mm
    EXPECT_NEAR(w.encoders(j, 0), q(j, 0) - 0.1, 1e-15);  // the encoder reads the model minus its zero
    EXPECT_EQ((w.measured - w.truth).norm(), 0.0);        // no noise asked for
  }
  // The noise: the 3-D RMS per sensor, in the log's units.
  Eigen::MatrixXd many = q.replicate(100, 1);
  o.noise_rms_3d = 1e-3;
  o.seed = 5;
  const WorkspaceSweep n = simulate_sweep(robot, many, o, {});
  const double rms_mm = std::sqrt((n.measured - n.truth).squaredNorm() / (200 * 2));
  EXPECT_NEAR(rms_mm, 1.0, 0.1);
  EXPECT_EQ((simulate_sweep(robot, many, o, {}).measured - n.measured).norm(), 0.0);  // seeded
  q(1, 3) = 5.0;                                                                      // beta_1 beyond the tube
  try {
    simulate_sweep(robot, q, o, {});
    FAIL() << "accepted an infeasible configuration";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("configuration 2"), std::string::npos) << e.what();
  }
}

// A point contact at an arc length (issue 27's simulator side): on and off at its times, sliding
// linearly, its force the sample's point force there, the truth bending at that point.
TEST(Simulate, PointContactSitsWhereItIsSaidToAndSlides) {
  const Scenario sc = parse_scenario_toml(R"(name = "point contact"
samples = 5
dt = 0.1
sensors = [0.5, 1]
[path]
waypoints = [[0.7853981633974483, 0, 0, 0.2, 0.12, 0.06], [0.7853981633974483, 0, 0, 0.2, 0.12, 0.06]]
[[load]]
type = "point_contact"
force = [0, 0.05, 0]
at = 0.4
to = 0.8
t_on = 0.1
t_off = 0.3
)",
                                          "pc");
  std::vector<SimulatedSample> out;
  simulate(ctrforce::testing::paper_table2_robot(), sc, [&](const SimulatedSample& s) { out.push_back(s); });
  ASSERT_EQ(out.size(), 5u);
  const double L = 0.2;
  EXPECT_EQ(out[0].true_force.norm(), 0.0);  // t = 0: before t_on
  ASSERT_EQ(out[1].loads.point_forces.size(), 1u);
  EXPECT_NEAR(out[1].loads.point_forces[0].s, 0.4 * L, 1e-12);  // t = 0.1: on, at `at`
  EXPECT_NEAR(out[2].loads.point_forces[0].s, 0.6 * L, 1e-12);  // halfway through the slide
  EXPECT_NEAR(out[1].true_force.y(), 0.05, 1e-15);
  EXPECT_EQ(out[3].true_force.norm(), 0.0);  // t = 0.3: released
  // The contact bends the truth: the tip moves with it.
  EXPECT_GT((out[1].true_tip - out[0].true_tip).norm(), 1e-3);
  try {
    parse_scenario_toml(
        "name = \"x\"\nsamples = 2\n[path]\nwaypoints = [[0,0,0,0.2,0.12,0.06],[0,0,0,0.2,0.12,0.06]]\n"
        "[[load]]\ntype = \"point_contact\"\nat = 0.2\nto = 0.4\n",
        "slide.toml")
        .validate(ctrforce::testing::paper_table2_robot(), "slide.toml");
    FAIL() << "accepted a sliding contact without t_off";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needs t_off"), std::string::npos) << e.what();
  }
}
