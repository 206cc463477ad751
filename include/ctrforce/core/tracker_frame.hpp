// ctrforce — the tracker front end: what turns a log as the lab's hardware writes it (tracker
// frame, its units, the coil off the backbone, encoder zeros) into the model's conventions
// (base frame, metres, backbone points, actuation of docs/design.md §1).
//
//   p_base = metres_per_unit * (R p_log + t)      (R, t: base-from-tracker, t in log units)
//   q_base_sensor = q_R * q_tracker_sensor         (orientations)
//   alpha_model = alpha_log + alpha_offset,  beta_model = beta_log + beta_offset
//   tracked point k = backbone point at its fraction + R_material offset_k
//
// The sensor offset is in the innermost tube's material frame at the sensor (the frame a coil
// glued into that tube turns with: z the tangent, x the tube's precurvature-free reference).
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"

namespace ctrforce {

struct TrackerFrame {
  /// Base-from-tracker rotation R (orthonormal, det +1) and translation t (log units).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::string units = "m";       ///< unit of the log's x_k, y_k, z_k: "m" or "mm"
  double metres_per_unit = 1.0;  ///< 1 for "m", 1e-3 for "mm"
  /// (3, NS) tracked point relative to its backbone point, innermost tube's material frame, m;
  /// empty: every tracked point is on the backbone.
  Eigen::Matrix3Xd sensor_offsets_m;
  /// (n) encoder zeros added to the log's alpha_i (rad) and beta_i (m); empty: none.
  Eigen::VectorXd alpha_offset_rad, beta_offset_m;

  static double metres_per(const std::string& units, const std::string& where);

  bool is_identity() const {
    return rotation == Eigen::Matrix3d::Identity() && translation.isZero(0.0) && metres_per_unit == 1.0 &&
           sensor_offsets_m.isZero(0.0) && alpha_offset_rad.isZero(0.0) && beta_offset_m.isZero(0.0);
  }

  /// Throws InputError naming `where` if R is not a rotation or an entry is not finite.
  void validate(const std::string& where) const;

  /// Throws InputError unless the offsets fit NS sensors and the actuator zeros n tubes.
  void check_sizes(int sensors, int tubes, const std::string& where) const;

  /// Log positions (3, NS), log units, tracker frame -> base frame, m (NaN stays NaN).
  Eigen::Matrix3Xd positions_to_base(const Eigen::Matrix3Xd& log) const {
    return metres_per_unit * ((rotation * log).colwise() + translation);
  }
  /// Base frame, m -> log units, tracker frame (what a tracker would write; simulation).
  Eigen::Matrix3Xd positions_to_log(const Eigen::Matrix3Xd& base_m) const {
    return rotation.transpose() * ((base_m / metres_per_unit).colwise() - translation);
  }
  /// Quaternions (4, NS) qw, qx, qy, qz sensor-to-tracker -> sensor-to-base (NaN stays NaN).
  Eigen::Matrix4Xd orientations_to_base(const Eigen::Matrix4Xd& log) const;
  /// Log actuation -> model actuation (encoder zeros added).
  Actuation actuation_to_model(const Actuation& log) const;
  /// Model actuation -> what the encoders would read.
  Actuation actuation_to_log(const Actuation& model) const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_TRACKER_FRAME)
CTRFORCE_INLINE double TrackerFrame::metres_per(const std::string& units, const std::string& where) {
  if (units == "m") return 1.0;
  if (units == "mm") return 1e-3;
  throw InputError(where + ": units = '" + units + "': expected \"m\" or \"mm\"");
}

CTRFORCE_INLINE void TrackerFrame::validate(const std::string& where) const {
  if (!rotation.allFinite() || !translation.allFinite() || !sensor_offsets_m.allFinite() ||
      !alpha_offset_rad.allFinite() || !beta_offset_m.allFinite())
    throw InputError(where + ": non-finite registration, offset or actuator zero");
  const double orth = (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm();
  if (orth > 1e-6 || rotation.determinant() < 0.0)
    throw InputError(where + ": registration rotation is not a rotation (|R^T R - I| = " + Robot::num(orth) +
                     ", det = " + Robot::num(rotation.determinant()) + ")");
  metres_per(units, where);
}

CTRFORCE_INLINE void TrackerFrame::check_sizes(int sensors, int tubes, const std::string& where) const {
  if (sensor_offsets_m.cols() != 0 && sensor_offsets_m.cols() != sensors)
    throw InputError(where + ": " + std::to_string(sensor_offsets_m.cols()) + " [[sensor]] offsets for " +
                     std::to_string(sensors) + " sensor(s)");
  for (const Eigen::VectorXd* v : {&alpha_offset_rad, &beta_offset_m})
    if (v->size() != 0 && v->size() != tubes)
      throw InputError(where + ": [actuation] offsets have " + std::to_string(v->size()) + " entries for " +
                       std::to_string(tubes) + " tube(s)");
}

CTRFORCE_INLINE Eigen::Matrix4Xd TrackerFrame::orientations_to_base(const Eigen::Matrix4Xd& log) const {
  const Eigen::Quaterniond qr(rotation);
  Eigen::Matrix4Xd out(4, log.cols());
  for (Eigen::Index k = 0; k < log.cols(); ++k) {
    const Eigen::Quaterniond qs(log(0, k), log(1, k), log(2, k), log(3, k));
    const Eigen::Quaterniond qb = qr * qs;
    out.col(k) << qb.w(), qb.x(), qb.y(), qb.z();
  }
  return out;
}

CTRFORCE_INLINE Actuation TrackerFrame::actuation_to_model(const Actuation& log) const {
  Actuation q = log;
  if (alpha_offset_rad.size() == q.alpha.size()) q.alpha += alpha_offset_rad;
  if (beta_offset_m.size() == q.beta.size()) q.beta += beta_offset_m;
  return q;
}

CTRFORCE_INLINE Actuation TrackerFrame::actuation_to_log(const Actuation& model) const {
  Actuation q = model;
  if (alpha_offset_rad.size() == q.alpha.size()) q.alpha -= alpha_offset_rad;
  if (beta_offset_m.size() == q.beta.size()) q.beta -= beta_offset_m;
  return q;
}
#endif  // CTRFORCE_DEFINE_TRACKER_FRAME

}  // namespace ctrforce
