// ctrforce simulate: a tracker log with Cosserat ground truth from a scenario.
#include <unistd.h>

#include <cstdio>

#include "command.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/simulate.hpp"

namespace ctrforce::cli {

namespace {

struct SimulateArgs {
  std::string robot, truth_robot, scenario, out;
};

int run(const SimulateArgs& a) {
  const Robot robot = load_robot(a.robot);
  const Robot truth = a.truth_robot.empty() ? robot : load_robot(a.truth_robot);
  if (truth.tube_count() != robot.tube_count())
    throw InputError(a.truth_robot + ": has " + std::to_string(truth.tube_count()) + " tubes, " + a.robot + " has " +
                     std::to_string(robot.tube_count()));
  const Scenario sc = parse_scenario_toml(read_text_file(a.scenario), a.scenario);
  sc.validate(robot, a.scenario);
  Output out(a.out);
  const CsvColumns<SimulatedSample> columns =
      simulated_columns(robot.tube_count(), static_cast<int>(sc.sensors.size()), sc.orientations);
  columns.write_header(out.stream());
  const long total = static_cast<long>(sc.path().size());
  const bool progress = isatty(fileno(stderr));
  long count = 0;
  simulate(truth, sc, [&](const SimulatedSample& s) {
    columns.write_row(out.stream(), s, 15);
    out.check();  // a failure later keeps every row written so far
    ++count;
    if (s.snapped)  // say which branch the simulation follows
      std::cerr << (progress ? "\r" : "") << "note: sample " << count << " (t = " << s.t
                << "): snap: the stable branch ended, the robot jumped to the nearest stable equilibrium (tip moved "
                << s.tip_jump_m * 1e3 << " mm, " << s.snap_energy_released_j * 1e3 << " mJ released, stability margin "
                << s.truth.stability.margin << ")\n";
    if (progress && count % 20 == 0) std::cerr << "\rsample " << count << " / " << total << std::flush;
  });
  if (progress) std::cerr << "\r" << total << " samples simulated\n";
  out.check();
  return 0;
}

}  // namespace

Command add_simulate(CLI::App& c) {
  auto a = std::make_shared<SimulateArgs>();
  c.add_option("--robot", a->robot, "Robot TOML file (log columns follow it)")->required();
  c.add_option("--scenario", a->scenario, "Scenario TOML (path, loads, sensors, noise)")->required();
  c.add_option("--truth-robot", a->truth_robot, "Robot used for the physics (model mismatch); default --robot");
  c.add_option("--out", a->out, "Log CSV (default or -: stdout)");
  return {&c, [a] { return run(*a); }};
}

}  // namespace ctrforce::cli
