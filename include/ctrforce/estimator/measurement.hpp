// ctrforce — what the sensors measured, and the whitened residual the estimators weigh:
// positions (noise position_noise per coordinate) and, for coils that report an orientation,
// the direction of the coil axis = the backbone tangent at the sensor (noise
// orientation_noise per direction, rad). 5-DOF coils measure only that axis; of a 6-DOF
// coil's rotation the roll about the backbone is not used (it needs the coil's mounting angle
// in the inner tube, which the model does not know).
#pragma once

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/pcs/tangent.hpp"
#include "ctrforce/pcs/types.hpp"

namespace ctrforce {

/// One sample's sensor readings, base frame.
struct SensorReadings {
  Eigen::Matrix3Xd positions;  ///< (3, NS) m; a non-finite entry is a dropout
  Eigen::Matrix3Xd axes;       ///< (3, NS) unit coil axes; a NaN column: none; empty: no orientations
};

/// Largest deviation of a quaternion's norm from 1 that is taken for rounding (and normalised).
constexpr double kQuaternionNormTolerance = 0.05;

/// Coil axes (the sensor frame's z axis in the base frame) from quaternions (4, NS) rows
/// qw, qx, qy, qz (sensor-to-base rotation). A column with a non-finite entry, or all zero (what
/// trackers send for a sensor out of the field), has no axis (NaN); a norm far from 1 is an
/// InputError naming `where` and the sensor.
CTRFORCE_INLINE Eigen::Matrix3Xd axes_from_quaternions(const Eigen::Matrix4Xd& q, const std::string& where);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_MEASUREMENT)
CTRFORCE_INLINE Eigen::Matrix3Xd axes_from_quaternions(const Eigen::Matrix4Xd& q, const std::string& where) {
  Eigen::Matrix3Xd axes(3, q.cols());
  for (Eigen::Index k = 0; k < q.cols(); ++k) {
    const Eigen::Vector4d c = q.col(k);
    const double norm = c.norm();
    if (!c.allFinite() || norm == 0.0) {
      axes.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    if (std::abs(norm - 1.0) > kQuaternionNormTolerance)
      throw InputError(where + ": sensor " + std::to_string(k + 1) + ": quaternion (qw, qx, qy, qz) has norm " +
                       std::to_string(norm) + ", expected 1");
    const double w = c(0) / norm, x = c(1) / norm, y = c(2) / norm, z = c(3) / norm;
    axes.col(k) << 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y);
  }
  return axes;
}
#endif

/// The whitened residual r = (y - h(x)) / sigma of one sample: 3 rows per sensor position, then
/// 2 per measured axis a: its tilt in the model's frame at the sensor, (R e1 . a, R e2 . a),
/// zero when the model's tangent R e3 is a. `orientation_noise` = 0 ignores the axes.
class WhitenedResidual {
 public:
  /// `position_noise`: per sensor (NS), m per coordinate.
  WhitenedResidual(const SensorReadings& y, Eigen::VectorXd position_noise, double orientation_noise);
  WhitenedResidual(const SensorReadings& y, double position_noise, double orientation_noise)
      : WhitenedResidual(y, Eigen::VectorXd::Constant(y.positions.cols(), position_noise), orientation_noise) {}

  const Eigen::VectorXd& position_noise() const { return sp_; }
  /// The noise of each row's coordinate (size()): position rows per sensor, then the axes'.
  Eigen::VectorXd row_noise() const;

  int position_rows() const { return static_cast<int>(3 * y_.positions.cols()); }
  int size() const { return position_rows() + 2 * static_cast<int>(axis_sensors_.size()); }
  /// The sensors whose axis enters (in row order).
  const std::vector<int>& axis_sensors() const { return axis_sensors_; }

  Eigen::VectorXd at(const PcsState& st) const;

  /// dh/dv, whitened (= -dr/dv), for the columns of the tangents at the state `st`: the sensor
  /// rows of Tangents::sensors, and for an axis d(R e_i . a) = (R e_i x a) . dphi.
  Eigen::MatrixXd prediction_jacobian(const pcs::Tangents& t, const PcsState& st) const;

 private:
  const SensorReadings& y_;
  Eigen::VectorXd sp_;
  double so_;
  std::vector<int> axis_sensors_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_MEASUREMENT)
CTRFORCE_INLINE WhitenedResidual::WhitenedResidual(const SensorReadings& y, Eigen::VectorXd position_noise,
                                                   double orientation_noise)
    : y_(y), sp_(std::move(position_noise)), so_(orientation_noise) {
  if (sp_.size() != y_.positions.cols())
    throw std::invalid_argument("WhitenedResidual: " + std::to_string(sp_.size()) + " noise levels for " +
                                std::to_string(y_.positions.cols()) + " sensors");
  if (so_ > 0.0 && y_.axes.cols() == y_.positions.cols())
    for (Eigen::Index k = 0; k < y_.axes.cols(); ++k)
      if (y_.axes.col(k).allFinite()) axis_sensors_.push_back(static_cast<int>(k));
}

CTRFORCE_INLINE Eigen::VectorXd WhitenedResidual::row_noise() const {
  Eigen::VectorXd s(size());
  for (Eigen::Index k = 0; k < sp_.size(); ++k) s.segment<3>(3 * k).setConstant(sp_(k));
  s.tail(size() - position_rows()).setConstant(so_);
  return s;
}

CTRFORCE_INLINE Eigen::VectorXd WhitenedResidual::at(const PcsState& st) const {
  Eigen::VectorXd r(size());
  const int np = position_rows();
  r.head(np) = (Eigen::Map<const Eigen::VectorXd>(y_.positions.data(), np) -
                Eigen::Map<const Eigen::VectorXd>(st.sensor_points.data(), np))
                   .cwiseQuotient(row_noise().head(np));
  for (std::size_t j = 0; j < axis_sensors_.size(); ++j) {
    const int k = axis_sensors_[j];
    const auto R = st.sensor_frames.middleCols<3>(3 * k);
    const Eigen::Vector3d a = y_.axes.col(k);
    r(np + 2 * static_cast<int>(j)) = R.col(0).dot(a) / so_;
    r(np + 2 * static_cast<int>(j) + 1) = R.col(1).dot(a) / so_;
  }
  return r;
}

CTRFORCE_INLINE Eigen::MatrixXd WhitenedResidual::prediction_jacobian(const pcs::Tangents& t,
                                                                      const PcsState& st) const {
  const int np = position_rows();
  Eigen::MatrixXd H(size(), t.sensors.cols());
  H.topRows(np) = row_noise().head(np).cwiseInverse().asDiagonal() * t.sensors;
  for (std::size_t j = 0; j < axis_sensors_.size(); ++j) {
    const int k = axis_sensors_[j];
    const auto R = st.sensor_frames.middleCols<3>(3 * k);
    const Eigen::Vector3d a = y_.axes.col(k);
    const auto rot = t.sensor_rotations.middleRows(3 * k, 3);
    H.row(np + 2 * static_cast<int>(j)).noalias() = -(R.col(0).cross(a)).transpose() * rot / so_;
    H.row(np + 2 * static_cast<int>(j) + 1).noalias() = -(R.col(1).cross(a)).transpose() * rot / so_;
  }
  return H;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_MEASUREMENT

}  // namespace ctrforce
