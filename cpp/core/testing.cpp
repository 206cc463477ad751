// ctrforce — the compiled core: the test kit (analytic references, truth simulations), compiled once for the project's
// own targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_TESTING

#include "ctrforce/simulation/testing.hpp"
