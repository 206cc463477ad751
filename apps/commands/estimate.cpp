// ctrforce estimate: contact forces and shape from a tracker log (CSV file or stdin).
#include <unistd.h>

#include <cstdio>

#include "command.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"

namespace ctrforce::cli {

namespace {

struct EstimateArgs {
  std::string robot, log, sensors, forces = "tip", config, out, shape_out, load_out, method, tracker;
  bool print_config = false;
  PlausibilityOptions plausibility;
};

int run(const EstimateArgs& a) {
  ObserverOptions obs;
  PcsOptions pcs;
  if (!a.config.empty()) parse_observer_toml(read_text_file(a.config), a.config, obs, pcs);
  if (!a.method.empty()) schema::set_choice(ObserverOptions::fields(), "method", a.method, "--method", obs);
  if (a.print_config) {
    std::cout << default_observer_toml(obs, pcs);
    std::cout.flush();
    if (!std::cout) throw InputError("stdout: write failed");
    return 0;
  }
  if (a.robot.empty() || a.log.empty()) throw InputError("estimate needs --robot and --log (or --print-config)");
  const Robot robot = load_robot(a.robot);
  const std::vector<double> sensors =
      a.sensors.empty() ? robot.sensor_fractions : parse_locations(a.sensors, "--sensors");
  if (sensors.empty()) throw InputError("no sensors: give --sensors f1,f2,.. or [[sensor]] entries in " + a.robot);
  const ForceLocationSpec forces = parse_force_locations(a.forces, "--forces");
  if (forces.located) {
    obs.locate_forces = true;
    obs.validate("--forces " + a.forces);
  }
  if (!a.load_out.empty() && !forces.line && !forces.patch)
    throw InputError("--load-out needs a line load (--forces line[:K])");
  const TrackerFrame frame = a.tracker.empty() ? TrackerFrame{} : load_tracker(a.tracker);
  frame.check_sizes(static_cast<int>(sensors.size()), robot.tube_count(), a.tracker);
  Estimator estimator = forces.patch ? Estimator::patch_load(robot, sensors, obs, pcs, frame.sensor_offsets_m)
                        : forces.line
                            ? Estimator::line_load(robot, forces.line, sensors, obs, pcs, frame.sensor_offsets_m)
                            : Estimator(robot, forces.fractions, sensors, obs, pcs, frame.sensor_offsets_m);

  std::ifstream file;
  const bool live = a.log == "-";
  if (!live) {
    check_input_file(a.log);
    file.open(a.log);
    if (!file) throw InputError(a.log + ": cannot open file");
  }
  std::istream& in = live ? std::cin : file;
  TrackerLogReader reader(in, live ? "<stdin>" : a.log, robot, static_cast<int>(sensors.size()),
                          a.tracker.empty() ? nullptr : &frame);

  Output out(a.out);
  std::unique_ptr<Output> shapes;
  if (!a.shape_out.empty()) {
    shapes = std::make_unique<Output>(a.shape_out);
    shapes->stream() << "t,s,x,y,z\n";
  }
  std::unique_ptr<Output> loads;
  if (!a.load_out.empty()) {
    loads = std::make_unique<Output>(a.load_out);
    loads->stream() << "t,s,wx,wy,wz\n";
  }
  const CsvColumns<Estimate> columns =
      estimate_columns(estimator.model().force_count(), estimator.method() == EstimatorMethod::Iekf,
                       estimator.model().sensor_count(), obs.locate_forces, forces.line > 0 || forces.patch);
  columns.write_header(out.stream());
  const bool progress = isatty(fileno(stderr)) && !live;
  long count = 0, warnings = 0;
  constexpr long kMaxWarnings = 10;  // then one line saying the rest are not shown
  StopOnSignal stop;
  RunOptions run_options;
  run_options.source = live ? "<stdin>" : a.log;
  run_options.plausibility = a.plausibility;
  run_options.record = false;  // rows go to the CSV as they come (a live log never ends)
  const SampleSource next = [&](TrackerSample& s) { return !StopOnSignal::received() && reader.next(s); };
  run_estimator(estimator, next, run_options, [&](const RunStep& step) {
    for (const SampleWarning& w : step.session.warnings()) {
      if (++warnings <= kMaxWarnings)
        std::cerr << "warning: " << step.session.where(step.sample) << ": sample " << w.sample << ": " << w.message
                  << "\n";
      else if (warnings == kMaxWarnings + 1)
        std::cerr << "warning: more implausible measurements follow; not shown (--warn-distance, --warn-jump)\n";
    }
    columns.write_row(out.stream(), step.estimate, 12);
    if (shapes) {
      const PcsState backbone = step.session.estimator().shape();
      write_shape_rows(shapes->stream(), step.estimate.t, backbone.s, backbone.position);
    }
    if (loads)
      write_shape_rows(loads->stream(), step.estimate.t, step.estimate.line.node_s, step.estimate.line.profile);
    if (live) out.check();  // behind a tracker: every estimate as soon as it exists
    ++count;
    if (progress && count % 100 == 0) std::cerr << "\rsample " << count << std::flush;
  });
  if (progress) std::cerr << "\rsamples: " << count << "\n";
  out.check();
  if (shapes) shapes->check();
  if (loads) loads->check();
  if (const int sig = StopOnSignal::received()) {
    std::cerr << "ctrforce estimate: stopped by signal " << sig << " after " << count
              << " samples; every processed row is written\n";
    return 128 + sig;
  }
  return 0;
}

}  // namespace

Command add_estimate(CLI::App& c) {
  auto a = std::make_shared<EstimateArgs>();
  c.add_option("--robot", a->robot, "Robot TOML file");
  c.add_option("--log", a->log, "Tracker log CSV, or - for stdin (live: one estimate per line, flushed)");
  c.add_option("--sensors", a->sensors, "Sensor locations f1,f2,.. (fractions of beta_1); default: robot file");
  c.add_option("--forces", a->forces,
               "Force locations: tip | N (k/N, k=1..N) | f1,f2,.. | free | free:K (K contacts at unknown points, "
               "located too: columns s_k, ss_k) | line | line:K (a distributed load in K basis functions: its "
               "resultant Fx,Fy,Fz and centroid s_c) | patch (one uniform load at an unknown place: its resultant, "
               "centroid and extent) (default tip)");
  c.add_option("--tracker", a->tracker,
               "Tracker file (TOML): registration, units, sensor offsets, encoder zeros (ctrforce calibrate "
               "--registration-out); default: the log is in the base frame, in m");
  c.add_option("--method", a->method, "Estimation method: iekf (default) | kpcs (overrides --config)");
  c.add_option("--config", a->config, "Estimator TOML (keys: ctrforce estimate --print-config)");
  c.add_option("--out", a->out, "Estimates CSV (default or -: stdout)");
  c.add_option("--shape-out", a->shape_out, "Estimated backbones, long form t,s,x,y,z");
  c.add_option("--load-out", a->load_out,
               "Line loads: the estimated load per length at the basis nodes, long form t,s,wx,wy,wz (m, N/m)");
  c.add_option("--warn-distance", a->plausibility.max_distance,
               "Warn when a sensor is farther than this from the estimated robot, in robot lengths (default 5; 0: "
               "off)")
      ->check(CLI::NonNegativeNumber);
  c.add_option("--warn-jump", a->plausibility.max_jump,
               "Warn when a sensor moves more than this between samples, in robot lengths (default 0.5; 0: off)")
      ->check(CLI::NonNegativeNumber);
  c.add_flag("--print-config", a->print_config,
             "Print every estimator option with its value (defaults, or --config's) as TOML");
  return {&c, [a] { return run(*a); }};
}

}  // namespace ctrforce::cli
