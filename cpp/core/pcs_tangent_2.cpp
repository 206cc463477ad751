// ctrforce — the compiled core: the analytic PCS tangents for two tubes (include/ctrforce/pcs/tangent.hpp).
#include "ctrforce/pcs/tangent.hpp"

namespace ctrforce::pcs {
CTRFORCE_PCS_TANGENTS_FOR(, 2);
}  // namespace ctrforce::pcs
