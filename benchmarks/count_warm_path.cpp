// A fixed amount of work for instruction counting, where wall-clock medians on a noisy machine
// cannot separate a 40 % difference: the benchmark's warm path (paper Table 2 robot, 400 samples
// of the paper's path, each warm-started from the last), with or without the stability test.
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null build/test/count_warm_path STABILITY FY
// STABILITY: 0 or 1; FY: tip force y-component, N. Instructions / 399 = per warm solve.
#include <cstdio>
#include <cstdlib>

#include "bench_support.hpp"
#include "ctrforce/cosserat.hpp"

using namespace ctrforce;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: count_warm_path STABILITY(0|1) FY(N)\n");
    return 2;
  }
  CosseratOptions options;
  options.stability_check = std::atoi(argv[1]) == 1;
  const double fy = std::atof(argv[2]);
  CosseratSolver solver(bench::table2_robot(), options);
  const int samples = 400;
  auto loads = [&](const Actuation& q) {
    return fy == 0.0 ? Loads::none() : Loads::tip(Eigen::Vector3d(0, fy, 0), q.robot_length());
  };
  CosseratResult r = solver.solve(bench::paper_path(0.0), loads(bench::paper_path(0.0)));
  int stable = 0;
  for (int k = 1; k < samples; ++k) {
    const Actuation q = bench::paper_path(double(k) / (samples - 1));
    r = solver.solve(q, loads(q), r.unknowns);
    stable += r.stability.stable;
  }
  std::printf("%d warm solves, %d tested stable\n", samples - 1, stable);
  return 0;
}
