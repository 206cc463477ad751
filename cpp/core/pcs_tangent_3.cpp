// ctrforce — the compiled core: the analytic PCS tangents for three tubes (include/ctrforce/pcs/tangent.hpp).
#include "ctrforce/pcs/tangent.hpp"

namespace ctrforce::pcs {
CTRFORCE_PCS_TANGENTS_FOR(, 3);
}  // namespace ctrforce::pcs
