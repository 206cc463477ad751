// The commands that live in the Python package (calibrate, sweep, live, replay, view, study: main.cpp's table)
// (SciPy's bounded least squares, OpenIGTLink through pyigtl, the Rerun viewer). The CLI hands the whole command line
// to `python -m ctrforce`, replacing this process, so the exit code, stdout and stderr are Python's.
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>

#include "command.hpp"

#ifndef CTRFORCE_CONFIGURED_PYTHON
#define CTRFORCE_CONFIGURED_PYTHON ""
#endif
#ifndef CTRFORCE_BUILD_PYTHONPATH
#define CTRFORCE_BUILD_PYTHONPATH ""
#endif

namespace ctrforce::cli {

namespace {

namespace fs = std::filesystem;

bool executable(const fs::path& p) {
  std::error_code ec;
  return !p.empty() && fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

/// The interpreter that has the ctrforce package: $CTRFORCE_PYTHON; the python3 beside this
/// executable (a venv's bin/, where pip put both); the one the build was configured with;
/// python3 on PATH.
std::string find_python() {
  if (const char* env = std::getenv("CTRFORCE_PYTHON"); env && *env) return env;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    for (const char* name : {"python3", "python"})
      if (executable(self.parent_path() / name)) return (self.parent_path() / name).string();
  if (executable(CTRFORCE_CONFIGURED_PYTHON)) return CTRFORCE_CONFIGURED_PYTHON;
  return "python3";
}

int run(const std::string& name, const std::vector<std::string>& rest) {
  const std::string python = find_python();
  // A build tree's CLI finds the staged package next to it (an installed one finds site-packages).
  if (const char* pp = std::getenv("PYTHONPATH"); (!pp || !*pp) && fs::is_directory(CTRFORCE_BUILD_PYTHONPATH))
    ::setenv("PYTHONPATH", CTRFORCE_BUILD_PYTHONPATH, 1);
  std::vector<std::string> args = {python, "-m", "ctrforce", name};
  args.insert(args.end(), rest.begin(), rest.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::cout.flush();
  ::execvp(python.c_str(), argv.data());
  throw InputError("ctrforce " + name + " runs in Python: cannot start '" + python + "' (" + std::strerror(errno) +
                   "); set CTRFORCE_PYTHON to an interpreter with the ctrforce package");
}

}  // namespace

Command add_python(CLI::App& command) {
  command.prefix_command();  // everything after the name goes to Python, --help included
  command.set_help_flag();
  return {&command, [c = &command] { return run(c->get_name(), c->remaining()); }};
}

}  // namespace ctrforce::cli
