// ctrforce — the compiled core: the Estimator facade, its measurement model, the PCS tracker, the plausibility
// checks and the run driver, compiled once for the project's own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_ESTIMATOR
#define CTRFORCE_DEFINE_ESTIMATOR_MEASUREMENT
#define CTRFORCE_DEFINE_ESTIMATOR_PCS_TRACKER
#define CTRFORCE_DEFINE_ESTIMATOR_PLAUSIBILITY
#define CTRFORCE_DEFINE_ESTIMATOR_SESSION
#define CTRFORCE_DEFINE_ESTIMATOR_TRAJECTORY
#define CTRFORCE_DEFINE_ESTIMATOR_TYPES

#include "ctrforce/estimator/estimator.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/plausibility.hpp"
#include "ctrforce/estimator/session.hpp"
#include "ctrforce/estimator/trajectory.hpp"
#include "ctrforce/estimator/types.hpp"
