// ctrforce — one sample of a tracker: the time, the actuation and what the sensors measured (a
// row of a tracker log, docs/reference/file-formats.md; the estimator's input).
#pragma once

#include <Eigen/Core>

#include "ctrforce/core/robot.hpp"

namespace ctrforce {

struct TrackerSample {
  double t = 0.0;
  Actuation q;
  Eigen::Matrix3Xd positions;  ///< (3, NS) measured sensor positions, base frame, m (NaN: dropout)
  /// (4, NS) sensor orientations qw, qx, qy, qz (sensor to base) where the log has the columns
  /// qw_k..qz_k (NaN for a sensor without them, or a dropout); empty if it has none.
  Eigen::Matrix4Xd orientations;
  /// (3) the known load load_fx, load_fy, load_fz (N, base frame, at the tip) where the log has
  /// those columns; empty otherwise.
  Eigen::VectorXd load;
  /// The log's other columns (TrackerLogReader::extra_names()) when asked for, NaN where a
  /// field is not a number; empty otherwise.
  Eigen::VectorXd extra;
  long line = 0;  ///< 1-based line number in the log (0: not from a file)
};

}  // namespace ctrforce
