// Shared fixtures for the C++ tests: the paper's robots built in code (independent of the
// TOML reader) and small helpers.
#pragma once
#include <cmath>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce::test {

inline Tube tube(double od, double id, double ls, double lc, double kappa, double E = 70e9, double G = 26.31e9) {
  return Tube{od, id, ls, lc, E, G, kappa};
}

/// Paper Table 2.
inline Robot table2_robot() {
  Robot r;
  r.tubes = {tube(0.515e-3, 0.385e-3, 0.165, 0.100, 6.46), tube(0.76e-3, 0.55e-3, 0.105, 0.050, 6.2),
             tube(0.9e-3, 0.8e-3, 0.085, 0.050, 5.0)};
  return r;
}

inline Actuation make_q(std::initializer_list<double> alpha, std::initializer_list<double> beta) {
  Eigen::VectorXd a(alpha.size()), b(beta.size());
  int i = 0;
  for (double v : alpha) a(i++) = v;
  i = 0;
  for (double v : beta) b(i++) = v;
  return Actuation(a, b);
}

/// Solver options for comparisons with analytic references: these tests check the model, so
/// integration error must be far below the tolerances they assert.
inline CosseratOptions tight_options() {
  CosseratOptions o;
  o.relative_tolerance = 1e-11;
  o.absolute_tolerance = 1e-13;
  o.residual_tolerance = 1e-10;
  return o;
}

}  // namespace ctrforce::test
