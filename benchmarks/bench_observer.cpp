// Estimator time per sample on the paper's path (issues 3 and 10): (forces, sensors) =
// (1 tip, 1 tip), (3, 3), (15, 15), (30, 30), (50, 50) at k/N of the robot length, for each
// method (second argument: 0 = kpcs, 1 = iekf, default options). Truth: Cosserat, tip force
// [0, 0.03, 0] N for (1, 1); a uniform distributed force [0, 0.1, 0] N/m over the exterior for
// the others. The truth is made once; the timed loop is Estimator::update only, from the second
// sample of a pass on (the steady state); BM_EstimatorStartUp times a pass's first sample (the
// iekf solves it twice, directly and by continuation on the data: estimator/iekf.hpp).
// BM_ContactUpdate: a 60 mN contact at 0.55 of the length, three sensors at k/3, 0.5 mm noise
// (issue 27's setting), the iekf at its defaults with forces 0 = at the tip, 1 = at k/3,
// 2 = one contact located (locate_forces), 3 = a line load in the default basis (--forces
// line), on the same log.
//   build/test/bench_observer --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <map>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io/lists.hpp"

using namespace ctrforce;

namespace {

struct Sample {
  Actuation q;
  Eigen::Matrix3Xd measured;
};

std::vector<double> fractions(int k) {
  std::vector<double> f;
  for (int i = 1; i <= k; ++i) f.push_back(double(i) / k);
  return f;
}

std::vector<Sample> truth(int points, int samples) {
  auto loads = [points](const Actuation& q, double) {
    if (points == 1) return Loads::tip(Eigen::Vector3d(0, 0.03, 0), q.robot_length());
    Loads l;
    l.distributed_forces.push_back({0.0, q.robot_length(), Eigen::Vector3d(0, 0.1, 0)});
    return l;
  };
  std::vector<Sample> out;
  for (const auto& s :
       testing::truth_along(bench::table2_robot(), bench::paper_path, samples, 0.01, loads, fractions(points)))
    out.push_back({s.q, s.measured});
  return out;
}

/// The paper's path, 400 samples, made once per point count.
const std::vector<Sample>& path_truth(int points) {
  static std::map<int, std::vector<Sample>> cache;
  if (!cache.count(points)) cache[points] = truth(points, 400);
  return cache[points];
}

/// The timed loop: Estimator::update over `data` (100 Hz), again from a force-free start at the
/// end; each pass's first sample untimed. `seen` gets every timed estimate.
template <typename Seen>
void time_updates(benchmark::State& state, Estimator& est, const std::vector<Sample>& data, Seen&& seen) {
  const int samples = static_cast<int>(data.size());
  int k = 0;
  double t = 0.0;
  for (auto _ : state) {
    if (k == samples || k == 0) {
      state.PauseTiming();
      est.reset();
      est.update(0.0, data[0].q, data[0].measured);
      k = 1;
      t = 0.01;
      state.ResumeTiming();
    }
    const Estimate e = est.update(t, data[k].q, data[k].measured);
    benchmark::DoNotOptimize(e.tip.data());
    seen(e);
    ++k;
    t += 0.01;
  }
}

void BM_EstimatorUpdate(benchmark::State& state) {
  const int points = static_cast<int>(state.range(0));
  ObserverOptions options;
  options.method = state.range(1) ? EstimatorMethod::Iekf : EstimatorMethod::Kpcs;
  Estimator est(bench::table2_robot(), fractions(points), fractions(points), options);
  double linearisations = 0, evaluations = 0;
  time_updates(state, est, path_truth(points), [&](const Estimate& e) {
    linearisations += e.linearisations;
    evaluations += e.evaluations;
  });
  state.counters["modes"] = est.mode().index + 1;
  state.counters["tangents"] = linearisations / static_cast<double>(state.iterations());  // iekf, per sample
  state.counters["evals"] = evaluations / static_cast<double>(state.iterations());
}

void BM_EstimatorStartUp(benchmark::State& state) {
  const int points = static_cast<int>(state.range(0));
  ObserverOptions options;
  options.method = state.range(1) ? EstimatorMethod::Iekf : EstimatorMethod::Kpcs;
  const Sample& first = path_truth(points)[0];
  Estimator est(bench::table2_robot(), fractions(points), fractions(points), options);
  for (auto _ : state) {
    est.reset();
    const Estimate e = est.update(0.0, first.q, first.measured);
    benchmark::DoNotOptimize(e.tip.data());
  }
}

const std::vector<Sample>& contact_truth() {
  static const std::vector<Sample> out = [] {
    auto loads = [](const Actuation& q, double) {
      Loads l;
      l.point_forces.push_back({0.55 * q.robot_length(), Eigen::Vector3d(0, 0.06, 0)});
      return l;
    };
    std::vector<Sample> v;
    for (const auto& s :
         testing::truth_along(bench::table2_robot(), bench::paper_path, 400, 0.01, loads, fractions(3), 0.5e-3, 3))
      v.push_back({s.q, s.measured});
    return v;
  }();
  return out;
}

void BM_ContactUpdate(benchmark::State& state) {
  const int layout = static_cast<int>(state.range(0));
  ObserverOptions options;
  options.locate_forces = layout == 2;
  Estimator est =
      layout == 3
          ? Estimator::line_load(bench::table2_robot(), ForceLocationSpec::kLineFunctions, fractions(3), options)
          : Estimator(bench::table2_robot(), layout == 1 ? fractions(3) : fractions(1), fractions(3), options);
  time_updates(state, est, contact_truth(), [](const Estimate&) {});
}

}  // namespace

BENCHMARK(BM_ContactUpdate)->ArgNames({"forces"})->DenseRange(0, 3)->Unit(benchmark::kMicrosecond)->Iterations(2000);
BENCHMARK(BM_EstimatorStartUp)
    ->ArgNames({"points", "iekf"})
    ->ArgsProduct({{1, 3, 15, 30, 50}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(20);
BENCHMARK(BM_EstimatorUpdate)
    ->ArgNames({"points", "iekf"})
    ->ArgsProduct({{1, 3, 15}, {0, 1}})
    ->Unit(benchmark::kMicrosecond)
    ->Iterations(2000);
BENCHMARK(BM_EstimatorUpdate)
    ->ArgNames({"points", "iekf"})
    ->ArgsProduct({{30, 50}, {0, 1}})
    ->Unit(benchmark::kMicrosecond)
    ->Iterations(400);
BENCHMARK_MAIN();
