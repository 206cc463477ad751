// ctrforce — the compiled core: the KPCS observer and its reduced linearisation, compiled once for the project's own
// targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_KPCS_OBSERVER
#define CTRFORCE_DEFINE_ESTIMATOR_REDUCED_LINEARISATION

#include "ctrforce/estimator/kpcs_observer.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
