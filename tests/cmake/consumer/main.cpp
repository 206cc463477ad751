// Solves the paper robot's unloaded shape through the installed headers; exit 0 if it converged.
#include <cstdio>

#include <ctrforce/core/version.hpp>
#include <ctrforce/simulation/shape.hpp>
#include <ctrforce/simulation/testing.hpp>

int main() {
  const ctrforce::ShapeResult r = ctrforce::compute_shape(
      ctrforce::ShapeModelKind::Pcs, ctrforce::testing::paper_table2_robot(), ctrforce::testing::paper_path(0.5));
  std::printf("ctrforce %s: tip %.6f %.6f %.6f\n", ctrforce::version(), r.tip.x(), r.tip.y(), r.tip.z());
  return r.converged ? 0 : 1;
}
