// ctrforce command-line tool (DESIGN §3). A thin shell: parse arguments, call the library,
// write files. No numerics here.
#include <cstdio>
#include <fstream>
#include <memory>

#include <cerrno>

#include <sys/stat.h>
#include <unistd.h>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "ctrforce/ctrforce.hpp"

namespace {

using namespace ctrforce;

struct ShapeArgs {
  std::string robot, alpha, beta, tip_force, out, model = "cosserat";
  std::vector<std::string> point_forces, distributed_forces;
};

Loads make_loads(const ShapeArgs& a, double robot_length) {
  Loads loads;
  if (!a.tip_force.empty()) {
    const auto f = parse_number_list(a.tip_force, "--tip-force", 3);
    loads.point_forces.push_back({robot_length, Eigen::Vector3d(f[0], f[1], f[2])});
  }
  for (const auto& text : a.point_forces) {
    const auto v = parse_number_list(text, "--point-force (s,fx,fy,fz)", 4);
    loads.point_forces.push_back({v[0], Eigen::Vector3d(v[1], v[2], v[3])});
  }
  for (const auto& text : a.distributed_forces) {
    const auto v = parse_number_list(text, "--distributed-force (s0,s1,wx,wy,wz)", 5);
    loads.distributed_forces.push_back({v[0], v[1], Eigen::Vector3d(v[2], v[3], v[4])});
  }
  return loads;
}

template <typename ShapeT>
int report_shape(const ShapeArgs& a, const ShapeT& shape, const Eigen::Vector3d& tip, double residual,
                 const char* residual_name) {
  std::ostream* tip_stream = &std::cout;
  if (a.out.empty()) {
    write_shape_csv(std::cout, shape);
    tip_stream = &std::cerr;  // keep stdout pure CSV
  } else {
    std::ofstream f(a.out);
    if (!f) throw InputError(a.out + ": cannot open for writing");
    write_shape_csv(f, shape);
    if (!f) throw InputError(a.out + ": write failed");
  }
  char line[200];
  std::snprintf(line, sizeof line, "tip [m]: %.9f %.9f %.9f  (model %s, %s %.1e)", tip.x(), tip.y(), tip.z(),
                a.model.c_str(), residual_name, residual);
  *tip_stream << line << '\n';
  return 0;
}

int run_shape(const ShapeArgs& a) {
  const Robot robot = load_robot(a.robot);
  const int n = robot.tube_count();
  const Actuation q(to_vector(parse_number_list(a.alpha, "--alpha", n)),
                    to_vector(parse_number_list(a.beta, "--beta", n)));
  q.validate(robot, "--alpha/--beta");
  const Loads loads = make_loads(a, q.robot_length());
  loads.validate(q.robot_length(), "loads");

  if (a.model == "cosserat") {
    CosseratSolver solver(robot);
    const CosseratResult r = solver.solve(q, loads);
    return report_shape(a, r, r.tip_position(), r.residual, "residual");
  }
  const PcsState r = a.model == "pcs" ? pcs_shape(robot, q, loads) : pcc_shape(robot, q, loads);
  return report_shape(a, r, r.tip, r.tau_L.size() ? r.tau_L.lpNorm<Eigen::Infinity>() : 0.0, "distal torsion");
}

struct EstimateArgs {
  std::string robot, log, sensors, forces = "tip", config, out, shape_out;
};

std::ofstream open_out(const std::string& path) {
  std::ofstream f(path);
  if (!f) throw InputError(path + ": cannot open for writing");
  return f;
}

int run_estimate(const EstimateArgs& a) {
  const Robot robot = load_robot(a.robot);
  const std::vector<double> sensors = a.sensors.empty() ? robot.sensor_fractions : parse_locations(a.sensors, "--sensors");
  if (sensors.empty())
    throw InputError("no sensors: give --sensors f1,f2,.. or [[sensor]] entries in " + a.robot);
  const std::vector<double> forces = parse_locations(a.forces, "--forces");
  ObserverOptions obs;
  PcsOptions pcs;
  if (!a.config.empty()) parse_observer_toml(read_text_file(a.config), a.config, obs, pcs);
  Estimator estimator(robot, forces, sensors, obs, pcs);

  std::ifstream file;
  const bool live = a.log == "-";
  if (!live) {
    file.open(a.log);
    if (!file) throw InputError(a.log + ": cannot open file");
  }
  std::istream& in = live ? std::cin : file;
  TrackerLogReader reader(in, live ? "<stdin>" : a.log, robot, static_cast<int>(sensors.size()));

  std::ofstream out_file, shape_file;
  if (!a.out.empty()) out_file = open_out(a.out);
  std::ostream& out = a.out.empty() ? std::cout : out_file;
  if (!a.shape_out.empty()) {
    shape_file = open_out(a.shape_out);
    shape_file << "t,s,x,y,z\n";
  }
  write_estimates_header(out, estimator.model().force_count());
  const bool progress = isatty(fileno(stderr)) && !live;
  TrackerSample sample;
  long count = 0;
  while (reader.next(sample)) {
    Estimate e;
    try {
      e = estimator.update(sample.t, sample.q, sample.positions);
    } catch (const std::exception& ex) {
      throw std::runtime_error(reader.where() + ": " + ex.what());
    }
    write_estimate_row(out, e);
    if (shape_file.is_open()) write_shape_rows(shape_file, e.t, estimator.shape());
    if (live) out.flush();  // behind a tracker: every estimate as soon as it exists
    if (progress && ++count % 100 == 0) std::cerr << "\rsample " << count << std::flush;
  }
  if (progress) std::cerr << "\rsamples: " << count << "\n";
  if (!out) throw InputError((a.out.empty() ? std::string("stdout") : a.out) + ": write failed");
  return 0;
}

struct SimulateArgs {
  std::string robot, truth_robot, scenario, out;
};

int run_simulate(const SimulateArgs& a) {
  const Robot robot = load_robot(a.robot);
  const Robot truth = a.truth_robot.empty() ? robot : load_robot(a.truth_robot);
  if (truth.tube_count() != robot.tube_count())
    throw InputError(a.truth_robot + ": has " + std::to_string(truth.tube_count()) + " tubes, " + a.robot + " has " +
                     std::to_string(robot.tube_count()));
  const Scenario sc = parse_scenario_toml(read_text_file(a.scenario), a.scenario);
  sc.validate(robot, a.scenario);
  std::ofstream file;
  if (!a.out.empty()) file = open_out(a.out);
  std::ostream& out = a.out.empty() ? std::cout : file;
  write_simulated_header(out, robot.tube_count(), static_cast<int>(sc.sensors.size()));
  const long total = static_cast<long>(sc.path().size());
  const bool progress = isatty(fileno(stderr));
  long count = 0;
  simulate(truth, sc, [&](const SimulatedSample& s) {
    write_simulated_row(out, s);
    out.flush();  // a failure later keeps every row written so far
    ++count;
    if (s.snapped)  // DESIGN §6: say which branch the simulation follows
      std::cerr << (progress ? "\r" : "") << "note: sample " << count << " (t = " << s.t << "): the equilibrium snapped (tip moved "
                << s.tip_jump_m * 1e3 << " mm); the simulation continues on the new branch\n";
    if (progress && count % 20 == 0) std::cerr << "\rsample " << count << " / " << total << std::flush;
  });
  if (progress) std::cerr << "\r" << total << " samples simulated\n";
  return 0;
}

int run_demo_command(const std::string& out_dir) {
  if (mkdir(out_dir.c_str(), 0755) != 0 && errno != EEXIST) throw InputError(out_dir + ": cannot create directory");
  const bool progress = isatty(fileno(stderr));
  const DemoSummary d = run_demo(out_dir, [&](long k, long n) {
    if (progress && k % 20 == 0) std::cerr << "\rsample " << k << " / " << n << std::flush;
  });
  if (progress) std::cerr << "\r";
  std::printf("ctrforce demo: the paper's constant-tip-force simulation (Table 2 robot, %ld samples, tip sensor)\n",
              d.samples);
  std::printf("  %-44s %10.4f %10.4f %10.4f  N\n", "true tip force", d.true_force.x(), d.true_force.y(), d.true_force.z());
  std::printf("  %-44s %10.4f %10.4f %10.4f  N\n", "estimated (mean of the last quarter)", d.estimated_force.x(),
              d.estimated_force.y(), d.estimated_force.z());
  std::printf("  %-44s %9.2f %%   direction %.2f deg\n", "force magnitude error", d.force_error_pct, d.force_angle_deg);
  std::printf("  %-44s %9.2f %%   (paper Fig. 4a: 25-35 %%)\n", "tip error, unloaded PCC model (of beta_1)", d.pcc_tip_error_pct);
  std::printf("  %-44s %9.3f %%   (second half of the path)\n", "tip error, KPCS estimate (of beta_1)", d.kpcs_tip_error_pct);
  std::printf("  %-44s %9.1f us (paper: 3.8 ms)\n", "estimator time per sample (median)", d.us_per_sample_median);
  std::printf("  wrote %s and %s\n", d.log_path.c_str(), d.estimates_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ctrforce: shape and contact-force estimation for concentric tube robots"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(ctrforce::version()));

  ShapeArgs shape;
  CLI::App* cmd_shape = app.add_subcommand("shape", "Loaded shape of a CTR; prints the tip, writes s,x,y,z CSV");
  cmd_shape->add_option("--robot", shape.robot, "Robot TOML file")->required();
  cmd_shape->add_option("--alpha", shape.alpha, "Tube rotations a1,a2,.. (rad), innermost first")->required();
  cmd_shape->add_option("--beta", shape.beta, "Exterior lengths b1,b2,.. (m), innermost first")->required();
  cmd_shape->add_option("--tip-force", shape.tip_force, "Tip force fx,fy,fz (N, base frame)");
  cmd_shape->add_option("--point-force", shape.point_forces, "Point force s,fx,fy,fz (m, N); repeatable");
  cmd_shape->add_option("--distributed-force", shape.distributed_forces,
                        "Uniform force s0,s1,wx,wy,wz (m, N/m) on [s0,s1]; repeatable");
  cmd_shape->add_option("--model", shape.model, "cosserat (exact), pcs (paper sec. 3) or pcc (unloaded baseline)")
      ->check(CLI::IsMember({"cosserat", "pcs", "pcc"}));
  cmd_shape->add_option("--out", shape.out, "Shape CSV file (default: stdout)");

  EstimateArgs est;
  CLI::App* cmd_est = app.add_subcommand("estimate", "Estimate contact forces and shape from a tracker log (CSV)");
  cmd_est->add_option("--robot", est.robot, "Robot TOML file")->required();
  cmd_est->add_option("--log", est.log, "Tracker log CSV, or - for stdin (live: one estimate per line, flushed)")->required();
  cmd_est->add_option("--sensors", est.sensors, "Sensor locations f1,f2,.. (fractions of beta_1); default: robot file");
  cmd_est->add_option("--forces", est.forces, "Force locations: tip | N (k/N, k=1..N) | f1,f2,.. (default tip)");
  cmd_est->add_option("--config", est.config, "Observer TOML (gamma, pi, omega_F, theta, dwell_samples, ...)");
  cmd_est->add_option("--out", est.out, "Estimates CSV (default: stdout)");
  cmd_est->add_option("--shape-out", est.shape_out, "Estimated backbones, long form t,s,x,y,z");

  SimulateArgs sim;
  CLI::App* cmd_sim = app.add_subcommand("simulate", "Make a tracker log with Cosserat ground truth from a scenario");
  cmd_sim->add_option("--robot", sim.robot, "Robot TOML file (log columns follow it)")->required();
  cmd_sim->add_option("--scenario", sim.scenario, "Scenario TOML (path, loads, sensors, noise)")->required();
  cmd_sim->add_option("--truth-robot", sim.truth_robot, "Robot used for the physics (model mismatch); default --robot");
  cmd_sim->add_option("--out", sim.out, "Log CSV (default: stdout)");

  std::string demo_dir = "ctrforce-demo";
  CLI::App* cmd_demo = app.add_subcommand("demo", "The paper's constant-tip-force simulation end to end (no files needed)");
  cmd_demo->add_option("--out-dir", demo_dir, "Where log.csv and estimates.csv go (default ./ctrforce-demo)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << " (run with --help)\n";
    return 2;
  }
  try {
    if (*cmd_shape) return run_shape(shape);
    if (*cmd_est) return run_estimate(est);
    if (*cmd_sim) return run_simulate(sim);
    if (*cmd_demo) return run_demo_command(demo_dir);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
