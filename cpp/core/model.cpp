// ctrforce — the compiled core: robot, loads, scenarios, shapes, simulation, tracker frame and the solver kit, compiled
// once for the project's own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ROBOT
#define CTRFORCE_DEFINE_LOADS
#define CTRFORCE_DEFINE_SCENARIO
#define CTRFORCE_DEFINE_SCENARIO_LOADS
#define CTRFORCE_DEFINE_SHAPE
#define CTRFORCE_DEFINE_SIMULATE
#define CTRFORCE_DEFINE_TRACKER_FRAME
#define CTRFORCE_DEFINE_WORKSPACE_SWEEP
#define CTRFORCE_DEFINE_SOLVER_CONTINUATION
#define CTRFORCE_DEFINE_SOLVER_NEWTON

#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/simulation/load_kinds.hpp"
#include "ctrforce/simulation/scenario.hpp"
#include "ctrforce/simulation/shape.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "ctrforce/simulation/workspace_sweep.hpp"
#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/newton.hpp"
