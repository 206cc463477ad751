// ctrforce — the compiled core: the KPCS observer's modes (the switched gains), compiled once for the project's own
// targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_ESTIMATOR_KPCS_MODE

#include "ctrforce/estimator/kpcs_mode.hpp"
