// ctrforce — the compiled core: the exact Cosserat model (shooting, integrator, solver) and branch following, compiled
// once for the project's own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_COSSERAT_INTEGRATOR
#define CTRFORCE_DEFINE_COSSERAT_SHOOTING
#define CTRFORCE_DEFINE_COSSERAT_SOLVER
#define CTRFORCE_DEFINE_COSSERAT_TYPES
#define CTRFORCE_DEFINE_BRANCH

#include "ctrforce/cosserat/integrator.hpp"
#include "ctrforce/cosserat/samples.hpp"
#include "ctrforce/cosserat/shooting.hpp"
#include "ctrforce/cosserat/solver.hpp"
#include "ctrforce/cosserat/stability_pass.hpp"
#include "ctrforce/cosserat/types.hpp"
#include "ctrforce/simulation/branch.hpp"
