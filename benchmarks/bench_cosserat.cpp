// Cosserat solve times on the paper's Table 2 robot (issue 2, item 6), at the defaults and at
// the accuracy of the public peers (0.05 mm tip, issue 28), and cold loaded solves over random
// configurations of both paper robots (issue 28, item 3).
//   build/test/bench_cosserat --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/io/robot_toml.hpp"

using namespace ctrforce;

namespace {

using bench::paper_path;
Robot robot() { return bench::table2_robot(); }
Actuation start() { return paper_path(0.0); }
/// The paper's simulation path (sec. 5.2) sampled at `samples` points.
Actuation path(int k, int samples) { return paper_path(double(k) / (samples - 1)); }

Loads load_for(const Actuation& q, double fy) {
  return fy == 0.0 ? Loads::none() : Loads::tip(Eigen::Vector3d(0, fy, 0), q.robot_length());
}

/// Reference: tight tolerances and CVODE Adams, i.e. independent of the default Runge-Kutta.
double tip_error_vs_tight(const Actuation& q, const Loads& l, const Eigen::Vector3d& tip) {
  CosseratOptions tight;
  tight.integrator = CosseratIntegrator::Adams;
  tight.relative_tolerance = 1e-12;
  tight.absolute_tolerance = 1e-14;
  tight.residual_tolerance = 1e-11;
  CosseratSolver ref(robot(), tight);
  return (ref.solve(q, l).tip_position() - tip).norm();
}

/// The accuracy the issue-28 comparison matched the peers at (0.05 mm at the tip; the
/// `tip_err_m` counter shows 0.04-0.06 mm loaded): looser integration and residual, 2 cm output
/// spacing.
CosseratOptions matched_accuracy() {
  CosseratOptions o;
  o.relative_tolerance = 1e-3;
  o.absolute_tolerance = 1e-5;
  o.residual_tolerance = 1e-3;
  o.output_spacing = 2e-2;
  o.max_step = 0.1;
  return o;
}

CosseratOptions options_for(const benchmark::State& state) {
  CosseratOptions o = state.range(3) == 1 ? matched_accuracy() : CosseratOptions{};
  o.integrator = state.range(1) == 1 ? CosseratIntegrator::Adams : CosseratIntegrator::RungeKutta;
  o.stability_check = state.range(2) == 1;  // the Jacobi stability test of every solution (issue 9)
  return o;
}

void BM_CosseratCold(benchmark::State& state) {
  const double fy = state.range(0) / 1000.0;
  CosseratSolver solver(robot(), options_for(state));
  const Actuation q = start();
  const Loads l = load_for(q, fy);
  CosseratResult r;
  for (auto _ : state) {
    r = solver.solve(q, l);  // zero guess every time
    benchmark::DoNotOptimize(r.position.data());
  }
  state.counters["iterations"] = r.iterations;
  state.counters["tip_err_m"] = tip_error_vs_tight(q, l, r.tip_position());
}

void BM_CosseratWarmPath(benchmark::State& state) {
  const double fy = state.range(0) / 1000.0;
  const int samples = 400;  // paper-like sampling density along the path
  CosseratSolver solver(robot(), options_for(state));
  CosseratResult r = solver.solve(path(0, samples), load_for(path(0, samples), fy));
  int k = 0, dir = 1;
  double iters = 0, n = 0, err = 0, carried = 0;
  for (auto _ : state) {
    k += dir;
    if (k == samples - 1 || k == 0) dir = -dir;
    const Actuation q = path(k, samples);
    r = solver.solve(q, load_for(q, fy), r.unknowns);
    iters += r.iterations;
    carried += r.stability.carried;
    n += 1;
    benchmark::DoNotOptimize(r.position.data());
  }
  const Actuation q = path(k, samples);  // after the timed loop
  err = tip_error_vs_tight(q, load_for(q, fy), r.tip_position());
  state.counters["iterations"] = iters / n;
  state.counters["tip_err_m"] = err;
  state.counters["carried"] = carried / n;  // share of stability verdicts carried (stability_reuse)
}

/// `count` configurations within the sweep's default limits (docs/calibration.md): every
/// alpha_i in [-pi, pi), the outermost exterior length between half and all of its curved
/// length, each inner tube beyond the next outer one by half to all of its own; redrawn until
/// beta_1 >= beta_2 >= ...
std::vector<Actuation> sweep_configurations(const Robot& robot, int count, unsigned seed) {
  const int n = robot.tube_count();
  Eigen::MatrixXd limits(n, 2);
  double lo = 0.0, hi = 0.0;
  for (int i = n - 1; i >= 0; --i) {
    const Tube& t = robot.tubes[i];
    lo += 0.5 * t.curved_length;
    hi = std::min(t.length(), hi + t.curved_length);
    limits.row(i) << lo, hi;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Actuation> out;
  while (static_cast<int>(out.size()) < count) {
    Eigen::VectorXd alpha(n), beta(n);
    for (int i = 0; i < n; ++i) alpha(i) = (2.0 * U(rng) - 1.0) * kPi;
    for (int i = 0; i < n; ++i) beta(i) = limits(i, 0) + (limits(i, 1) - limits(i, 0)) * U(rng);
    bool ordered = true;
    for (int i = 0; i + 1 < n; ++i) ordered = ordered && beta(i) >= beta(i + 1);
    if (ordered) out.emplace_back(alpha, beta);
  }
  return out;
}

/// A cold solve under a 0.05 N lateral tip force at each of 30 random configurations of a
/// paper robot (1: Table 1, 2: Table 2), defaults. Counters: the per-configuration times
/// (the fastest of the benchmark's 10 iterations, so that one busy moment of this noisy
/// machine does not set the maximum) as median, 90th percentile and maximum, and the
/// configurations whose first equilibrium was unstable (the stable-branch search ran).
void BM_CosseratColdLoaded(benchmark::State& state) {
  const std::string file = state.range(0) == 1 ? "/robots/paper_table1.toml" : "/robots/paper_table2.toml";
  const Robot robot = load_robot(CTRFORCE_SOURCE_DIR + file);
  const std::vector<Actuation> configurations = sweep_configurations(robot, 30, 3);
  CosseratSolver solver(robot);
  std::vector<double> fastest(configurations.size(), 1e300);
  int searched = 0, failed = 0;
  for (auto _ : state) {
    searched = failed = 0;
    for (std::size_t k = 0; k < configurations.size(); ++k) {
      const Actuation& q = configurations[k];
      const auto t0 = std::chrono::steady_clock::now();
      const CosseratResult r = solver.try_solve(q, Loads::tip(Eigen::Vector3d(0.05, 0, 0), q.robot_length()));
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      fastest[k] = std::min(fastest[k], ms);
      failed += !r.converged();
      searched += r.message.find("stable branch") != std::string::npos;
      benchmark::DoNotOptimize(r.position.data());
    }
  }
  std::vector<double> sorted = fastest;
  std::sort(sorted.begin(), sorted.end());
  auto quantile = [&](double p) { return sorted[static_cast<std::size_t>(p * (sorted.size() - 1) + 0.5)]; };
  state.counters["median_ms"] = quantile(0.5);
  state.counters["p90_ms"] = quantile(0.9);
  state.counters["max_ms"] = sorted.back();
  state.counters["searched"] = searched;
  state.counters["failed"] = failed;
}

}  // namespace

// Arguments: tip force y-component in mN (0 = unloaded, 20 = the issue's [0, 0.02, 0] N);
// integrator (0 = Runge-Kutta, the default; 1 = CVODE Adams); stability test (0 = off, 1 = on,
// the default); accuracy (0 = the defaults, 1 = matched to the peers, matched_accuracy()).
BENCHMARK(BM_CosseratCold)
    ->ArgsProduct({{0, 20}, {0, 1}, {0, 1}, {0, 1}})
    ->ArgNames({"mN", "adams", "stability", "matched"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CosseratWarmPath)
    ->ArgsProduct({{0, 20}, {0, 1}, {0, 1}, {0, 1}})
    ->ArgNames({"mN", "adams", "stability", "matched"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CosseratColdLoaded)->Arg(1)->Arg(2)->ArgName("table")->Unit(benchmark::kMillisecond)->Iterations(10);
BENCHMARK_MAIN();
