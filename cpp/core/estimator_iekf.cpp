// ctrforce — the compiled core: the iterated Kalman estimator and its parts (force and contact priors, innovation gate,
// MAP solve, start-up, model use), its dense SPD algebra and damped step, compiled once for the project's own targets
// (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_CONTACT_PRIOR
#define CTRFORCE_DEFINE_ESTIMATOR_FORCE_PRIOR
#define CTRFORCE_DEFINE_ESTIMATOR_IEKF
#define CTRFORCE_DEFINE_ESTIMATOR_IEKF_MODEL
#define CTRFORCE_DEFINE_ESTIMATOR_IEKF_START_UP
#define CTRFORCE_DEFINE_ESTIMATOR_INNOVATION_GATE
#define CTRFORCE_DEFINE_ESTIMATOR_MAP_SOLVE
#define CTRFORCE_DEFINE_SOLVER_DAMPED_STEP

#include "ctrforce/estimator/iekf.hpp"
