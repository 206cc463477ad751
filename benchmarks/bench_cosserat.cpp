// Cosserat solve times on the paper's Table 2 robot (issue 2, item 6).
//   build/test/bench_cosserat --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <cmath>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"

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

CosseratOptions options_for(const benchmark::State& state) {
  CosseratOptions o;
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
  double iters = 0, n = 0, err = 0;
  for (auto _ : state) {
    k += dir;
    if (k == samples - 1 || k == 0) dir = -dir;
    const Actuation q = path(k, samples);
    r = solver.solve(q, load_for(q, fy), r.unknowns);
    iters += r.iterations;
    n += 1;
    benchmark::DoNotOptimize(r.position.data());
  }
  const Actuation q = path(k, samples);  // after the timed loop
  err = tip_error_vs_tight(q, load_for(q, fy), r.tip_position());
  state.counters["iterations"] = iters / n;
  state.counters["tip_err_m"] = err;
}

}  // namespace

// Arguments: tip force y-component in mN (0 = unloaded, 20 = the issue's [0, 0.02, 0] N);
// integrator (0 = Runge-Kutta, the default; 1 = CVODE Adams); stability test (0 = off, 1 = on,
// the default).
BENCHMARK(BM_CosseratCold)
    ->ArgsProduct({{0, 20}, {0, 1}, {0, 1}})
    ->ArgNames({"mN", "adams", "stability"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CosseratWarmPath)
    ->ArgsProduct({{0, 20}, {0, 1}, {0, 1}})
    ->ArgNames({"mN", "adams", "stability"})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
