// ctrforce — the compiled core: the iterated Kalman estimator, its dense SPD algebra and damped step, compiled once for
// the project's own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_IEKF
#define CTRFORCE_DEFINE_SOLVER_DAMPED_STEP

#include "ctrforce/estimator/iekf.hpp"
