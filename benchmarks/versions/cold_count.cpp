// A fixed amount of cold-start work for instruction counts (header-only, no CMake): REPS cold
// solves at the start of the paper's path (sec. 5.2) on the Table 2 robot at bench_cosserat's
// matched_accuracy() settings, each from the zero guess. Build and count like warm_count.cpp:
//   g++ -O3 -DNDEBUG -std=c++17 -include ctrforce/io/robot_toml.hpp -Iinclude -I/usr/include/eigen3 \
//     benchmarks/versions/cold_count.cpp -o cold_count -lsundials_arkode -lsundials_cvode \
//     -lsundials_nvecserial -lsundials_generic
//   valgrind --tool=callgrind --callgrind-out-file=/dev/null ./cold_count 0 1 100
//   usage: cold_count FY STABILITY [REPS]   (FY: tip force y-component, N; STABILITY: 0 or 1)
#include <cstdio>
#include <cstdlib>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/paper.hpp"

using namespace ctrforce;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: cold_count FY STABILITY [REPS]\n");
    return 2;
  }
  const double fy = std::atof(argv[1]);
  const int reps = argc > 3 ? std::atoi(argv[3]) : 100;
  CosseratOptions o;  // bench_cosserat.cpp's matched_accuracy()
  o.relative_tolerance = 1e-3;
  o.absolute_tolerance = 1e-5;
  o.residual_tolerance = 1e-3;
  o.output_spacing = 2e-2;
  o.max_step = 0.1;
  o.stability_check = std::atoi(argv[2]) == 1;
  CosseratSolver solver(paper_table2_robot(), o);
  Eigen::VectorXd q0(6);
  q0 << kPi / 4, 0, 0, 0.2, 0.12, 0.06;
  const Actuation a(q0.head(3), q0.tail(3));
  const Loads l = fy == 0.0 ? Loads::none() : Loads::tip(Eigen::Vector3d(0, fy, 0), a.robot_length());
  CosseratResult r;
  for (int k = 0; k < reps; ++k) r = solver.solve(a, l);
  std::printf("tip %.12f %.12f %.12f m, %d Newton iterations, margin %.6g\n", r.tip_position().x(),
              r.tip_position().y(), r.tip_position().z(), r.iterations, r.stability.margin);
  return 0;
}
