// A fixed amount of work that compiles against this tree's headers and against old commits'
// (header-only, no CMake): 399 warm solves along the paper's path (sec. 5.2) on the Table 2
// robot, each warm-started from the last. Instruction counts of it compare versions where the
// wall clock of this 2-core VM cannot (see count.sh).
//   usage: warm_count FY [STABILITY [MATCHED]]   (FY: tip force y-component, N; STABILITY: 0 or
//   1; MATCHED: 1 for bench_cosserat's matched_accuracy() settings, 0.05 mm at the tip)
#include <cstdio>
#include <cstdlib>

#include "ctrforce/cosserat.hpp"
#if __has_include("ctrforce/simulation/paper.hpp")
#include "ctrforce/simulation/paper.hpp"
namespace {
ctrforce::Robot table2_robot() { return ctrforce::paper_table2_robot(); }
}  // namespace
#else  // trees before the header layout of 1fda148 (e002ff8: count.sh's default)
#include "ctrforce/demo.hpp"
namespace {
ctrforce::Robot table2_robot() {
  return ctrforce::parse_robot_toml(ctrforce::builtin_table2_robot_toml(), "<Table 2 robot>");
}
}  // namespace
#endif

using namespace ctrforce;

namespace {
Actuation path(double u) {
  Eigen::VectorXd q0(6), q1(6);
  q0 << kPi / 4, 0, 0, 0.2, 0.12, 0.06;
  q1 << kPi / 3, kPi / 5, -kPi / 3, 0.21, 0.14, 0.07;
  const Eigen::VectorXd q = q0 + (q1 - q0) * u;
  Actuation a;
  a.alpha = q.head(3);
  a.beta = q.tail(3);
  return a;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: warm_count FY [STABILITY [MATCHED]]\n");
    return 2;
  }
  const double fy = std::atof(argv[1]);
  const Robot robot = table2_robot();
  CosseratOptions options;
  if (argc > 3 && std::atoi(argv[3]) == 1) {  // bench_cosserat.cpp's matched_accuracy()
    options.relative_tolerance = 1e-3;
    options.absolute_tolerance = 1e-5;
    options.residual_tolerance = 1e-3;
    options.output_spacing = 2e-2;
    options.max_step = 0.1;
  }
#ifdef WARM_COUNT_HAS_STABILITY
  options.stability_check = argc > 2 && std::atoi(argv[2]) == 1;
#endif
  CosseratSolver solver(robot, options);
  auto loads = [&](const Actuation& q) {
    return fy == 0.0 ? Loads::none() : Loads::tip(Eigen::Vector3d(0, fy, 0), q.robot_length());
  };
  CosseratResult r = solver.solve(path(0), loads(path(0)));
  double iterations = 0;
  for (int k = 1; k < 400; ++k) {
    const Actuation q = path(k / 399.0);
    r = solver.solve(q, loads(q), r.unknowns);
    iterations += r.iterations;
  }
  std::printf("tip %.12f %.12f %.12f m, %.3f Newton iterations per solve\n", r.tip_position().x(), r.tip_position().y(),
              r.tip_position().z(), iterations / 399);
  return 0;
}
