// Shared benchmark fixtures: the test kit's Table 2 robot and paper path (sec. 5.2).
#pragma once

#include "ctrforce/simulation/testing.hpp"

namespace ctrforce::bench {

inline Robot table2_robot() { return testing::paper_table2_robot(); }
using testing::paper_path;

}  // namespace ctrforce::bench
