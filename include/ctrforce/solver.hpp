// ctrforce — the numerical kit the models share (one implementation each):
//   solver/newton.hpp        damped Newton: Armijo backtracking, trust radius, Broyden updates
//   solver/continuation.hpp  natural-parameter continuation, adaptive steps
//   solver/num_diff.hpp      finite-difference Jacobians
//   solver/damped_step.hpp   a Gauss-Newton step held in a box (Levenberg-Marquardt damping)
//   solver/spd_factor.hpp    SPD matrices by their Cholesky factor: solves, inverse
#pragma once

#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/damped_step.hpp"
#include "ctrforce/solver/newton.hpp"
#include "ctrforce/solver/num_diff.hpp"
#include "ctrforce/solver/spd_factor.hpp"
