// ctrforce command-line tool: one subcommand per file under commands/, listed in the table below.
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands/command.hpp"
#include "ctrforce/core/version.hpp"

namespace ctrforce::cli {

const std::vector<CommandSpec>& command_table() {
  static const std::vector<CommandSpec> table = {
      {"shape", "Loaded shape of a CTR; prints the tip, writes s,x,y,z CSV", add_shape},
      {"estimate", "Estimate contact forces and shape from a tracker log (CSV)", add_estimate},
      {"simulate", "Make a tracker log with Cosserat ground truth from a scenario", add_simulate},
      {"demo", "The paper's constant-tip-force simulation end to end (no files needed)", add_demo},
      {"calibrate", "Fit tube parameters, tracker registration and sensor offset to tracker logs", add_python},
      {"sweep", "Write an unloaded workspace sweep (the data collection plan, or its simulated measurement)",
       add_python},
      {"live", "Estimate live from an OpenIGTLink tracker (PLUS) and serve the estimates", add_python},
      {"replay", "Serve a tracker log as a PLUS-like OpenIGTLink server", add_python},
      {"view", "3-D view of shape, sensors and forces with time plots (Rerun)", add_python},
      {"study", "Monte Carlo accuracy and sensor-placement studies (simulate, estimate, score) on Dask", add_python},
  };
  return table;
}

}  // namespace ctrforce::cli

int main(int argc, char** argv) {
  using namespace ctrforce::cli;
  CLI::App app{"ctrforce: shape and contact-force estimation for concentric tube robots"};
  app.require_subcommand(0, 1);  // none given: our own message below, naming the commands
  app.set_version_flag("--version", std::string(ctrforce::version()));
  std::vector<Command> commands;
  std::string names;  // "shape, estimate, ..., study": the message of a missing or unknown command
  for (const CommandSpec& spec : command_table()) {
    const std::string name = spec.name;
    const std::string python = spec.add == add_python ? " (Python; ctrforce " + name + " --help)" : "";
    commands.push_back(spec.add(*app.add_subcommand(name, spec.help + python)));
    names += (names.empty() ? "" : ", ") + name;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ExtrasError& e) {
    // `ctrforce shap`, `ctrforce --bogus`: name what was not understood and what would be.
    std::cerr << "error: " << e.what() << "; commands: " << names << " (run with --help)\n";
    return 2;
  } catch (const CLI::ParseError& e) {
    std::cerr << "error: " << e.what() << " (run with --help)\n";
    return 2;
  }
  if (app.get_subcommands().empty()) {
    std::cerr << "error: a command is required: " << names << " (run with --help)\n";
    return 2;
  }
  try {
    for (const Command& c : commands)
      if (*c.app) return c.run();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
