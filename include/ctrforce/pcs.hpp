// ctrforce — piecewise-constant-strain (PCS) kinematics of externally loaded CTRs (paper
// sec. 3, ref. [32]) and the unloaded PCC baseline. The concept is split along its parts:
//   pcs/types.hpp        options, state, Jacobians
//   pcs/grid.hpp         the model's constants and the pieces of one actuation
//   pcs/sweep.hpp        one sweep base -> tip (paper eq. 1-8)
//   pcs/fixed_point.hpp  the force-point fixed point (Fig. 3)
//   pcs/jacobians.hpp    eq. 15 through the fixed point
//   pcs/load_basis.hpp   a distributed load in K basis functions, as point forces
//   pcs/model.hpp        PcsModel: evaluate, torsion solve (Theorem 1), PCC, pcs_shape
#pragma once

#include "ctrforce/pcs/model.hpp"
