// Estimator time per sample on the paper's path (issues 3 and 10): (forces, sensors) =
// (1 tip, 1 tip), (3, 3), (15, 15), (30, 30), (50, 50) at k/N of the robot length, for each
// method (second argument: 0 = kpcs, 1 = iekf, default options). Truth: Cosserat, tip force
// [0, 0.03, 0] N for (1, 1); a uniform distributed force [0, 0.1, 0] N/m over the exterior for
// the others. The truth is made once; the timed loop is Estimator::update only, from the second
// sample of a pass on (the steady state); BM_EstimatorStartUp times a pass's first sample (the
// iekf solves it twice, directly and by continuation on the data: estimator/iekf.hpp).
//   build/test/bench_observer --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <map>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/estimator.hpp"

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

void BM_EstimatorUpdate(benchmark::State& state) {
  const int points = static_cast<int>(state.range(0));
  ObserverOptions options;
  options.method = state.range(1) ? EstimatorMethod::Iekf : EstimatorMethod::Kpcs;
  const auto& data = path_truth(points);
  const int samples = static_cast<int>(data.size());
  Estimator est(bench::table2_robot(), fractions(points), fractions(points), options);
  int k = 0;
  double t = 0.0, linearisations = 0, evaluations = 0;
  for (auto _ : state) {
    if (k == samples || k == 0) {  // (again) from a force-free start; its first sample untimed
      state.PauseTiming();
      est.reset();
      est.update(0.0, data[0].q, data[0].measured);
      k = 1;
      t = 0.01;
      state.ResumeTiming();
    }
    const Estimate e = est.update(t, data[k].q, data[k].measured);
    benchmark::DoNotOptimize(e.tip.data());
    linearisations += e.linearisations;
    evaluations += e.evaluations;
    ++k;
    t += 0.01;
  }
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

}  // namespace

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
