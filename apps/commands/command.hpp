// The ctrforce CLI's subcommands: each file under commands/ adds one with its options and the
// function that runs it. A thin shell: parse, call the library, write files; no numerics.
#pragma once

#include <csignal>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "ctrforce/core/errors.hpp"

namespace ctrforce::cli {

/// A registered subcommand: its CLI11 parser and what runs when it was chosen.
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

/// Adds a command's options to its (created) subcommand and returns what runs it.
using AddCommand = Command (*)(CLI::App& command);

/// One row of the command table: the name, the summary in `ctrforce --help`, and how it is
/// added (`add_python` for the commands of the Python package).
struct CommandSpec {
  const char* name;
  const char* help;
  AddCommand add;
};

/// Every command, in the order of `ctrforce --help` (main.cpp; the one list of them).
const std::vector<CommandSpec>& command_table();

Command add_shape(CLI::App& command);
Command add_estimate(CLI::App& command);
Command add_simulate(CLI::App& command);
Command add_demo(CLI::App& command);
/// A command of the Python package: the rest of the command line goes to `python -m ctrforce`.
Command add_python(CLI::App& command);

/// SIGINT / SIGTERM while a command runs: a flag the command's sample loop checks, so it stops
/// between samples, flushes what it wrote and exits 128 + signal (instead of dying with rows
/// still buffered). Installed without SA_RESTART so a blocking read of stdin returns.
class StopOnSignal {
 public:
  StopOnSignal() {
    received() = 0;  // initialise the flag before any handler can run
    struct sigaction sa = {};
    sa.sa_handler = [](int sig) { received() = sig; };
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopOnSignal() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;
  /// The signal received so far (0: none).
  static volatile std::sig_atomic_t& received() {
    static volatile std::sig_atomic_t sig = 0;
    return sig;
  }

 private:
  struct sigaction old_int_ = {}, old_term_ = {};
};

/// An output stream: `path` (created or truncated), or stdout for "" or "-". Every write is
/// checked by `check` (non-zero exit naming the file when a write failed).
class Output {
 public:
  explicit Output(const std::string& path) : path_(path.empty() || path == "-" ? "" : path) {
    if (!path_.empty()) {
      file_.open(path_);
      if (!file_) throw InputError(path_ + ": cannot open for writing");
    }
  }
  std::ostream& stream() { return path_.empty() ? std::cout : file_; }
  bool is_stdout() const { return path_.empty(); }
  const std::string& name() const { return path_.empty() ? stdout_name() : path_; }
  /// Flush and throw if any write so far failed (a full disk, a closed pipe).
  void check() {
    stream().flush();
    if (!stream()) throw InputError(name() + ": write failed");
  }

 private:
  static const std::string& stdout_name() {
    static const std::string s = "stdout";
    return s;
  }
  std::string path_;
  std::ofstream file_;
};

}  // namespace ctrforce::cli
