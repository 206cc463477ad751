// ctrforce — the compiled core: the analytic PCS tangents for four tubes (include/ctrforce/pcs/tangent.hpp).
#include "ctrforce/pcs/tangent.hpp"

namespace ctrforce::pcs {
CTRFORCE_PCS_TANGENTS_FOR(, 4);
}  // namespace ctrforce::pcs
