// ctrforce demo: the paper's constant-tip-force simulation end to end, no files needed.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "command.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/simulation/metrics.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "ctrforce/simulation/simulate.hpp"

namespace ctrforce::cli {

namespace {

// The built-in run (Cosserat truth -> tracker log -> the default estimator -> estimates).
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
DemoSummary run_demo(const std::string& out_dir, const std::function<void(long, long)>& progress) {
  const Robot robot = paper_table2_robot();
  const Scenario sc = parse_scenario_toml(paper_constant_tip_scenario_toml(), "<built-in scenario>");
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
  const long total = static_cast<long>(sc.path().size());
  std::vector<SimulatedSample> samples;
  simulate(robot, sc, [&](const SimulatedSample& s) {
    log_columns.write_row(log, s, 15);
    samples.push_back(s);
    if (progress) progress(static_cast<long>(samples.size()), total);
  });
  RunOptions run;
  run.source = d.log_path;
  const TrackerLog seen = simulated_tracker_log(samples);  // what the tracker saw, as log.csv has it
  const Trajectory tr = run_estimator(estimator, TrackerLogRows(seen), run, [&](const RunStep& step) {
    estimate_cols.write_row(est_out, step.estimate, 12);
  });
  d.samples = tr.samples;
  const PcsModel pcc(robot, {}, sc.sensors);
  metrics::Rows pcc_tip(total, 3), true_tip(total, 3), true_force(total, 3);
  Eigen::VectorXd beta1(total);
  for (long k = 0; k < total; ++k) {
    const SimulatedSample& s = samples[static_cast<std::size_t>(k)];
    pcc_tip.row(k) = pcc.pcc(s.q, false).tip.transpose();
    true_tip.row(k) = s.true_tip.transpose();
    true_force.row(k) = s.true_force.transpose();
    beta1(k) = s.q.robot_length();
  }
  const metrics::Rows force = tr.resultant_force(), tip = tr.tip;
  // The unloaded model over the path, the estimate over its second half, the force over the last quarter.
  d.pcc_tip_error_pct = 100 * metrics::tip_error(pcc_tip, true_tip, beta1).mean();
  d.estimate_tip_error_pct = 100 * metrics::tip_error(tip, true_tip, beta1).tail(total - total / 2).mean();
  metrics::Mask last_quarter = metrics::Mask::Constant(total, false);
  last_quarter.tail(total / 4) = true;
  const metrics::MeanForceError fe = metrics::mean_force_error(force, true_force, last_quarter);
  d.force_error_pct = 100 * fe.magnitude;
  d.force_angle_deg = fe.angle_deg;
  d.estimated_force = force.bottomRows(total / 4).colwise().mean().transpose();
  d.true_force = true_force.row(total - 1).transpose();
  std::vector<double> times(tr.update_seconds.data(), tr.update_seconds.data() + tr.update_seconds.size());
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  d.us_per_sample_median = 1e6 * times[times.size() / 2];
  if (!log || !est_out) throw InputError(out_dir + ": write failed");
  return d;
}

int run(const std::string& out_dir) {
  if (mkdir(out_dir.c_str(), 0755) != 0 && errno != EEXIST) throw InputError(out_dir + ": cannot create directory");
  const bool progress = isatty(fileno(stderr));
  const DemoSummary d = run_demo(out_dir, [&](long k, long n) {
    if (progress && k % 20 == 0) std::cerr << "\rsample " << k << " / " << n << std::flush;
  });
  if (progress) std::cerr << "\r";
  std::printf("ctrforce demo: the paper's constant-tip-force simulation (Table 2 robot, %ld samples, tip sensor)\n",
              d.samples);
  std::printf("  %-44s %10.4f %10.4f %10.4f  N\n", "true tip force", d.true_force.x(), d.true_force.y(),
              d.true_force.z());
  std::printf("  %-44s %10.4f %10.4f %10.4f  N\n", "estimated (mean of the last quarter)", d.estimated_force.x(),
              d.estimated_force.y(), d.estimated_force.z());
  std::printf("  %-44s %9.2f %%   direction %.2f deg\n", "force magnitude error", d.force_error_pct, d.force_angle_deg);
  std::printf("  %-44s %9.2f %%   (paper Fig. 4a: 25-35 %%)\n", "tip error, unloaded PCC model (of beta_1)",
              d.pcc_tip_error_pct);
  const std::string tip_label = "tip error, " + d.method + " estimate (of beta_1)";
  std::printf("  %-44s %9.3f %%   (second half of the path)\n", tip_label.c_str(), d.estimate_tip_error_pct);
  std::printf("  %-44s %9.1f us (paper: 3.8 ms)\n", "estimator time per sample (median)", d.us_per_sample_median);
  std::printf("  wrote %s and %s\n", d.log_path.c_str(), d.estimates_path.c_str());
  std::fflush(stdout);
  if (std::ferror(stdout)) throw InputError("stdout: write failed");
  return 0;
}

}  // namespace

Command add_demo(CLI::App& c) {
  auto dir = std::make_shared<std::string>("ctrforce-demo");
  c.add_option("--out-dir", *dir, "Where log.csv and estimates.csv go (default ./ctrforce-demo)");
  return {&c, [dir] { return run(*dir); }};
}

}  // namespace ctrforce::cli
