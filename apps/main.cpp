// ctrforce command-line tool: one subcommand per file under commands/ (register them below).
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands/command.hpp"
#include "ctrforce/version.hpp"

int main(int argc, char** argv) {
  using namespace ctrforce::cli;
  CLI::App app{"ctrforce: shape and contact-force estimation for concentric tube robots"};
  app.require_subcommand(0, 1);  // none given: our own message below, naming the commands
  app.set_version_flag("--version", std::string(ctrforce::version()));
  std::vector<Command> commands;
  for (Registrar r : {register_shape, register_estimate, register_simulate, register_demo, register_calibrate,
                      register_sweep, register_live, register_replay, register_view, register_study})
    commands.push_back(r(app));
  std::string names;  // "shape, estimate, ..., study": the message of a missing or unknown command
  for (const Command& c : commands) names += (names.empty() ? "" : ", ") + c.app->get_name();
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
