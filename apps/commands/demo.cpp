// ctrforce demo: the paper's constant-tip-force simulation end to end, no files needed.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <string>

#include "command.hpp"
#include "ctrforce/demo.hpp"

namespace ctrforce::cli {

namespace {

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

Command register_demo(CLI::App& parent) {
  auto dir = std::make_shared<std::string>("ctrforce-demo");
  CLI::App* c = parent.add_subcommand("demo", "The paper's constant-tip-force simulation end to end (no files needed)");
  c->add_option("--out-dir", *dir, "Where log.csv and estimates.csv go (default ./ctrforce-demo)");
  return {c, [dir] { return run(*dir); }};
}

}  // namespace ctrforce::cli
