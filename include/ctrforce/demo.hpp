// ctrforce — the built-in demo: the paper's constant-tip-force simulation end to end
// (Cosserat truth -> tracker log -> the default estimator -> estimates), with a summary.
#pragma once

#include <algorithm>
#include <chrono>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "ctrforce/config.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/observer.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/simulate.hpp"

namespace ctrforce {

/// The paper's Table 2 robot (same as robots/paper_table2.toml; a test keeps them equal).
CTRFORCE_INLINE const char* builtin_table2_robot_toml();
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_DEMO)
CTRFORCE_INLINE const char* builtin_table2_robot_toml() {
  return R"toml(name = "three-tube simulation robot (paper, Table 2)"
[[tube]]
outer_diameter = 0.515e-3
inner_diameter = 0.385e-3
straight_length = 0.165
curved_length = 0.100
youngs_modulus = 70e9
shear_modulus = 26.31e9
precurvature = 6.46
[[tube]]
outer_diameter = 0.76e-3
inner_diameter = 0.55e-3
straight_length = 0.105
curved_length = 0.050
youngs_modulus = 70e9
shear_modulus = 26.31e9
precurvature = 6.2
[[tube]]
outer_diameter = 0.9e-3
inner_diameter = 0.8e-3
straight_length = 0.085
curved_length = 0.050
youngs_modulus = 70e9
shear_modulus = 26.31e9
precurvature = 5.0
[[sensor]]
fraction = 1.0
)toml";
}
#endif

/// The paper's constant-tip-force simulation (sec. 5.2): its actuator path, a tip force that
/// gives the unloaded model a 25-35 % tip error, a tip sensor, no noise.
CTRFORCE_INLINE const char* builtin_constant_tip_scenario_toml();
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_DEMO)
CTRFORCE_INLINE const char* builtin_constant_tip_scenario_toml() {
  return R"toml(name = "paper sec. 5.2: constant tip force"
samples = 400
dt = 0.01
sensors = [1.0]
[path]
waypoints = [[0.7853981633974483, 0.0, 0.0, 0.2, 0.12, 0.06],
             [1.0471975511965976, 0.6283185307179586, -1.0471975511965976, 0.21, 0.14, 0.07]]
[[load]]
type = "tip"
force = [0.0, 0.03, 0.0]
)toml";
}
#endif

struct DemoSummary {
  std::string log_path, estimates_path;
  long samples = 0;
  Eigen::Vector3d true_force = Eigen::Vector3d::Zero();
  Eigen::Vector3d estimated_force = Eigen::Vector3d::Zero();  ///< mean over the last quarter
  double force_error_pct = 0, force_angle_deg = 0;
  double pcc_tip_error_pct = 0;       ///< unloaded PCC model vs truth, mean over the path, % beta_1
  std::string method;                 ///< the estimator's method (its default: "iekf")
  double estimate_tip_error_pct = 0;  ///< estimator vs truth, mean over the second half, % beta_1
  double us_per_sample_median = 0;
};

/// Run the demo, writing log.csv and estimates.csv into `out_dir` (which must exist).
CTRFORCE_INLINE DemoSummary run_demo(const std::string& out_dir, const std::function<void(long, long)>& progress = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_DEMO)
CTRFORCE_INLINE DemoSummary run_demo(const std::string& out_dir, const std::function<void(long, long)>& progress) {
  const Robot robot = parse_robot_toml(builtin_table2_robot_toml(), "<built-in robot>");
  const Scenario sc = parse_scenario_toml(builtin_constant_tip_scenario_toml(), "<built-in scenario>");
  DemoSummary d;
  d.log_path = out_dir + "/log.csv";
  d.estimates_path = out_dir + "/estimates.csv";
  std::ofstream log(d.log_path), est_out(d.estimates_path);
  if (!log) throw InputError(d.log_path + ": cannot open for writing");
  if (!est_out) throw InputError(d.estimates_path + ": cannot open for writing");
  const CsvColumns<SimulatedSample> log_columns =
      simulated_columns(robot.tube_count(), static_cast<int>(sc.sensors.size()), sc.orientations);
  log_columns.write_header(log);
  Estimator estimator(robot, {1.0}, sc.sensors);
  d.method = method_name(estimator.method());
  // The columns `ctrforce estimate` writes for the same method (error bars for the iekf).
  const CsvColumns<Estimate> estimate_cols =
      estimate_columns(1, estimator.method() == EstimatorMethod::Iekf, static_cast<int>(sc.sensors.size()));
  estimate_cols.write_header(est_out);
  const PcsModel pcc(robot, {}, sc.sensors);
  const long total = static_cast<long>(sc.path().size());
  std::vector<double> times;
  std::vector<Eigen::Vector3d> forces;
  simulate(robot, sc, [&](const SimulatedSample& s) {
    log_columns.write_row(log, s, 15);
    const auto t0 = std::chrono::steady_clock::now();
    const Estimate e = estimator.update(s.t, s.q, s.measured);
    times.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    estimate_cols.write_row(est_out, e, 12);
    const double L = s.q.robot_length();
    d.pcc_tip_error_pct += 100 * (pcc.pcc(s.q, false).tip - s.true_tip).norm() / L / total;
    if (d.samples >= total / 2) d.estimate_tip_error_pct += 100 * (e.tip - s.true_tip).norm() / L / (total - total / 2);
    if (d.samples >= total - total / 4) forces.push_back(e.forces.col(0));
    d.true_force = s.true_force;
    ++d.samples;
    if (progress) progress(d.samples, total);
  });
  for (const auto& f : forces) d.estimated_force += f / static_cast<double>(forces.size());
  d.force_error_pct = 100 * std::abs(d.estimated_force.norm() - d.true_force.norm()) / d.true_force.norm();
  d.force_angle_deg =
      std::acos(std::clamp(d.estimated_force.normalized().dot(d.true_force.normalized()), -1.0, 1.0)) * 180 / kPi;
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  d.us_per_sample_median = times[times.size() / 2];
  if (!log || !est_out) throw InputError(out_dir + ": write failed");
  return d;
}
#endif

}  // namespace ctrforce
