// ctrforce — the compiled core: the PCS model (grid, sweep, fixed point, Jacobians), compiled once for the project's
// own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_PCS_FIXED_POINT
#define CTRFORCE_DEFINE_PCS_GRID
#define CTRFORCE_DEFINE_PCS_JACOBIANS
#define CTRFORCE_DEFINE_PCS_LOAD_BASIS
#define CTRFORCE_DEFINE_PCS_MODEL
#define CTRFORCE_DEFINE_PCS_SWEEP
#define CTRFORCE_DEFINE_PCS_TYPES

#include "ctrforce/pcs/fixed_point.hpp"
#include "ctrforce/pcs/grid.hpp"
#include "ctrforce/pcs/jacobians.hpp"
#include "ctrforce/pcs/load_basis.hpp"
#include "ctrforce/pcs/model.hpp"
#include "ctrforce/pcs/sweep.hpp"
#include "ctrforce/pcs/types.hpp"
