// ctrforce — the compiled core: robot, loads, scenarios, shapes, simulation, tracker frame and the solver kit, compiled
// once for the project's own targets (include/ctrforce/config.hpp).
#define CTRFORCE_DEFINE_ROBOT
#define CTRFORCE_DEFINE_LOADS
#define CTRFORCE_DEFINE_SCENARIO
#define CTRFORCE_DEFINE_SCENARIO_LOADS
#define CTRFORCE_DEFINE_SHAPE
#define CTRFORCE_DEFINE_SIMULATE
#define CTRFORCE_DEFINE_TRACKER_FRAME
#define CTRFORCE_DEFINE_SOLVER_CONTINUATION
#define CTRFORCE_DEFINE_SOLVER_NEWTON

#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/scenario.hpp"
#include "ctrforce/scenario_loads.hpp"
#include "ctrforce/shape.hpp"
#include "ctrforce/simulate.hpp"
#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/newton.hpp"
#include "ctrforce/tracker_frame.hpp"
