// ctrforce — the compiled core: the iterated Kalman estimator and its dense SPD algebra, compiled once for the
// project's own targets (include/ctrforce/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_IEKF

#include "ctrforce/estimator/iekf.hpp"
