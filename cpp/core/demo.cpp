// ctrforce — the compiled core: the demo's built-in run, compiled once for the project's own targets
// (include/ctrforce/config.hpp).
#define CTRFORCE_DEFINE_DEMO

#include "ctrforce/demo.hpp"
