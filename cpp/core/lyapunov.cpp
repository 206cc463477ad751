// ctrforce — the compiled core: the Lyapunov solve and the observer gain design, compiled once for the project's own
// targets (include/ctrforce/core/config.hpp).
#define CTRFORCE_DEFINE_LYAPUNOV

#include "ctrforce/estimator/lyapunov.hpp"
