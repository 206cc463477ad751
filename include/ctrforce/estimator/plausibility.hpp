// ctrforce — plausibility of tracker measurements. A sensor far from the estimated robot, or
// one that jumped between two samples, is almost always a tracker or set-up problem (the wrong
// frame or units, swapped sensors, a coil out of its field), not a force: the estimator still
// runs, and the caller warns the user with the sample.
#pragma once

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"

namespace ctrforce {

struct PlausibilityOptions {
  double max_distance = 5.0;  ///< measured sensor to the estimated one, in robot lengths (beta_1); 0: off
  double max_jump = 0.5;      ///< a sensor's motion between two samples, in robot lengths; 0: off
};

class PlausibilityCheck {
 public:
  explicit PlausibilityCheck(PlausibilityOptions options = {}) : o_(options) {}

  /// What is implausible at one sample (empty: nothing), one message per sensor and kind.
  /// measured / estimated: (3, NS) m; non-finite measured columns (dropouts) are skipped.
  std::vector<std::string> check(const Eigen::Matrix3Xd& measured, const Eigen::Matrix3Xd& estimated,
                                 double robot_length);

 private:
  PlausibilityOptions o_;
  Eigen::Matrix3Xd last_;  // the last finite measurement of each sensor
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_PLAUSIBILITY)
CTRFORCE_INLINE std::vector<std::string> PlausibilityCheck::check(const Eigen::Matrix3Xd& measured,
                                                                  const Eigen::Matrix3Xd& estimated,
                                                                  double robot_length) {
  std::vector<std::string> out;
  auto say = [&](Eigen::Index k, const char* verb, double d, const char* where, double bound) {
    std::ostringstream os;
    os.precision(3);
    os << "sensor " << k + 1 << " " << verb << " " << d << " m " << where << " (more than " << bound
       << " robot lengths): check the tracker's frame, units and sensor order";
    out.push_back(os.str());
  };
  for (Eigen::Index k = 0; k < measured.cols(); ++k) {
    if (!measured.col(k).allFinite()) continue;
    const double d = (measured.col(k) - estimated.col(k)).norm();
    if (o_.max_distance > 0 && d > o_.max_distance * robot_length)
      say(k, "is", d, "from the estimated robot", o_.max_distance);
    if (o_.max_jump > 0 && last_.cols() == measured.cols() && last_.col(k).allFinite()) {
      const double jump = (measured.col(k) - last_.col(k)).norm();
      if (jump > o_.max_jump * robot_length) say(k, "moved", jump, "since the previous sample", o_.max_jump);
    }
  }
  if (last_.cols() != measured.cols()) last_ = measured;
  for (Eigen::Index k = 0; k < measured.cols(); ++k)
    if (measured.col(k).allFinite()) last_.col(k) = measured.col(k);
  return out;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_PLAUSIBILITY

}  // namespace ctrforce
