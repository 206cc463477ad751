// PCS evaluation / Jacobian times and the PCS-vs-Cosserat convergence table (issue 3).
//   build/test/bench_pcs --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/pcs.hpp"

using namespace ctrforce;

namespace {
Robot robot() { return bench::table2_robot(); }
Actuation q_start() { return bench::paper_path(0.0); }
std::vector<double> fractions(int k) {
  std::vector<double> f;
  for (int i = 1; i <= k; ++i) f.push_back(double(i) / k);
  return f;
}
Eigen::Matrix3Xd forces(int k, double total_fy) {
  Eigen::Matrix3Xd F = Eigen::Matrix3Xd::Zero(3, k);
  F.row(1).setConstant(total_fy / k);
  return F;
}

// Arg: force/sensor count (1, 3, 15). One fixed-point PCS evaluation warm-started from P.
void BM_PcsEvaluate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  PcsModel m(robot(), fractions(k), fractions(k));
  const Eigen::Matrix3Xd F = forces(k, 0.02);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  const PcsState st = m.solve(q_start(), F, tau0, false);
  for (auto _ : state) benchmark::DoNotOptimize(m.evaluate(q_start(), F, tau0, &st.force_points).tip);
}

void BM_PcsJacobians(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  PcsModel m(robot(), fractions(k), fractions(k));
  const Eigen::Matrix3Xd F = forces(k, 0.02);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  m.solve(q_start(), F, tau0, false);
  for (auto _ : state) benchmark::DoNotOptimize(m.jacobians(q_start(), F, tau0).J_tauF.data());
}

// Convergence: tip distance to a tight Cosserat solve, % of beta_1, for h pieces per section,
// tip force [0, 0.02, 0] N at the path end (range(1) = 1: midpoint scheme, 0: paper's scheme).
void BM_PcsConvergence(benchmark::State& state) {
  PcsOptions o;
  o.pieces_per_section = static_cast<int>(state.range(0));
  o.midpoint = state.range(1) == 1;
  const Actuation q = bench::paper_path(1.0);
  PcsModel m(robot(), {1.0}, {1.0}, o);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  PcsState st;
  for (auto _ : state) {
    tau0.setZero();
    st = m.solve(q, forces(1, 0.02), tau0, false);
  }
  CosseratOptions tight;
  tight.relative_tolerance = 1e-11;
  tight.absolute_tolerance = 1e-13;
  tight.residual_tolerance = 1e-10;
  const Eigen::Vector3d truth =
      CosseratSolver(robot(), tight).solve(q, Loads::tip(Eigen::Vector3d(0, 0.02, 0), 0.21)).tip_position();
  state.counters["tip_err_pct_beta1"] = 100 * (st.tip - truth).norm() / 0.21;
}
}  // namespace

BENCHMARK(BM_PcsEvaluate)->Arg(1)->Arg(3)->Arg(15)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcsJacobians)->Arg(1)->Arg(3)->Arg(15)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PcsConvergence)->ArgsProduct({{1, 2, 5, 10, 20, 40}, {0, 1}})->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
