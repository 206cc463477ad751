// ctrforce — the compiled core: the PCS tangents' entry points and tube-count dispatch, compiled once for the
// project's own targets (include/ctrforce/core/config.hpp); the instantiations are in pcs_tangent_<tubes>.cpp.
#define CTRFORCE_DEFINE_PCS_TANGENT

#include "ctrforce/pcs/tangent.hpp"
