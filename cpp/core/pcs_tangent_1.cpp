// ctrforce — the compiled core: the analytic PCS tangents for one tube (include/ctrforce/pcs/tangent.hpp).
#include "ctrforce/pcs/tangent.hpp"

namespace ctrforce::pcs {
CTRFORCE_PCS_TANGENTS_FOR(, 1);
}  // namespace ctrforce::pcs
