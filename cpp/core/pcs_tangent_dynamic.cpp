// ctrforce — the compiled core: the analytic PCS tangents for any number of tubes (include/ctrforce/pcs/tangent.hpp).
#include "ctrforce/pcs/tangent.hpp"

namespace ctrforce::pcs {
CTRFORCE_PCS_TANGENTS_FOR(, Eigen::Dynamic);
}  // namespace ctrforce::pcs
