// Shared benchmark fixtures: the paper's Table 2 robot and its simulation path (sec. 5.2).
#pragma once
#include <string>

#include "ctrforce/io.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce::bench {

inline Robot table2_robot() { return load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table2.toml"); }

/// Linear from [pi/4, 0, 0, 0.2, 0.12, 0.06] to [pi/3, pi/5, -pi/3, 0.21, 0.14, 0.07]; u in [0, 1].
inline Actuation paper_path(double u) {
  Eigen::VectorXd q0(6), q1(6);
  q0 << kPi / 4, 0, 0, 0.2, 0.12, 0.06;
  q1 << kPi / 3, kPi / 5, -kPi / 3, 0.21, 0.14, 0.07;
  return Actuation::from_q(q0 + (q1 - q0) * u);
}

}  // namespace ctrforce::bench
