// ctrforce — a simulation scenario: actuator path, loads, sensors, tracker noise (plain data;
// read by io/scenario_toml.hpp, run by simulate.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat/types.hpp"
#include "ctrforce/simulation/load_kinds.hpp"

namespace ctrforce {

/// A simulation: actuator path, loads, sensors, tracker noise.
struct Scenario {
  std::string name;
  /// Actuator path: piecewise linear through `waypoints` (each q = [alpha; beta], 2n) over
  /// `samples` samples in total; or, if `step` is set, from waypoints[0] to waypoints[1] in
  /// per-sample increments `step` (the paper's Table 3), each joint stopping at its end value.
  std::vector<Eigen::VectorXd> waypoints;
  int samples = 100;
  Eigen::VectorXd step;
  double dt = 0.01;  ///< s
  std::vector<LoadSpec> loads;
  std::vector<double> sensors{1.0};
  double noise_rms_3d = 0.0;  ///< m, RMS of the 3-D position error per sensor
  unsigned noise_seed = 1;
  /// Write sensor orientations (qw_k..qz_k: the inner tube's material frame at the sensor, a
  /// coil fixed in it) with a random rotation error of RMS angle orientation_noise_rms_3d (rad).
  bool orientations = false;
  double orientation_noise_rms_3d = 0.0;

  void validate(const Robot& robot, const std::string& source = "scenario") const;

  static constexpr int kMaxSamples = 10000000;

  /// Samples the `step` path needs (a double: checked against kMaxSamples before any cast).
  double step_count() const;

  /// The actuation at every sample.
  std::vector<Actuation> path() const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO)
CTRFORCE_INLINE void Scenario::validate(const Robot& robot, const std::string& source) const {
  const int n2 = 2 * robot.tube_count();
  if (waypoints.size() < 2) throw InputError(source + ": path needs at least 2 waypoints");
  for (std::size_t k = 0; k < waypoints.size(); ++k) {
    if (waypoints[k].size() != n2)
      throw InputError(source + ": waypoint " + std::to_string(k + 1) + " has " + std::to_string(waypoints[k].size()) +
                       " values, expected " + std::to_string(n2) + " (alpha_1..alpha_n, beta_1..beta_n)");
    Actuation::from_q(waypoints[k]).validate(robot, source + ": waypoint " + std::to_string(k + 1));
  }
  if (step.size() && step.size() != n2)
    throw InputError(source + ": step has " + std::to_string(step.size()) + " values, expected " + std::to_string(n2));
  if (step.size() && waypoints.size() != 2) throw InputError(source + ": step needs exactly 2 waypoints (start, end)");
  if (!step.size() && samples < 2)
    throw InputError(source + ": samples = " + std::to_string(samples) + " must be >= 2");
  if (!(dt > 0) || !(dt <= 3600)) throw InputError(source + ": dt = " + Robot::num(dt) + " s must be in (0, 3600]");
  if (!(noise_rms_3d >= 0) || !(noise_rms_3d <= 1))
    throw InputError(source + ": noise_rms_3d = " + Robot::num(noise_rms_3d) + " m must be in [0, 1]");
  if (!(orientation_noise_rms_3d >= 0) || !(orientation_noise_rms_3d <= 1))
    throw InputError(source + ": orientation_noise_rms_3d = " + Robot::num(orientation_noise_rms_3d) +
                     " rad must be in [0, 1]");
  if (orientation_noise_rms_3d > 0 && !orientations)
    throw InputError(source + ": orientation_noise_rms_3d needs orientations = true");
  if (step.size()) {
    const double count = step_count();
    if (!(count <= kMaxSamples))
      throw InputError(source + ": step gives " + Robot::num(count) +
                       " samples from the first waypoint to the second (at most " + std::to_string(kMaxSamples) + ")");
  }
  if (sensors.empty()) throw InputError(source + ": sensors: need at least one sensor fraction");
  for (double f : sensors)
    if (!(f > 0 && f <= 1)) throw InputError(source + ": sensor fraction " + Robot::num(f) + " must be in (0, 1]");
  for (std::size_t k = 0; k < loads.size(); ++k)
    std::visit([&](const auto& l) { l.validate(source + ": load " + std::to_string(k + 1)); }, loads[k]);
}

CTRFORCE_INLINE double Scenario::step_count() const {
  double count = 1;
  for (Eigen::Index j = 0; j < step.size(); ++j)
    if (step(j) != 0.0)
      count = std::max(count, 1 + std::ceil(std::abs(waypoints[1](j) - waypoints[0](j)) / std::abs(step(j)) - 1e-9));
  return count;
}

CTRFORCE_INLINE std::vector<Actuation> Scenario::path() const {
  std::vector<Eigen::VectorXd> q;
  if (step.size()) {
    const Eigen::VectorXd a = waypoints[0], b = waypoints[1];
    const double steps = step_count();
    if (!(steps <= kMaxSamples)) throw InputError("scenario: step gives " + Robot::num(steps) + " samples");
    const int count = static_cast<int>(steps);
    for (int k = 0; k < count; ++k) {
      Eigen::VectorXd v = a;
      for (Eigen::Index j = 0; j < a.size(); ++j) {
        const double target = a(j) + k * step(j);
        v(j) = step(j) == 0.0
                   ? a(j)
                   : (step(j) > 0 ? std::min(target, std::max(a(j), b(j))) : std::max(target, std::min(a(j), b(j))));
      }
      q.push_back(v);
    }
  } else {
    const int segs = static_cast<int>(waypoints.size()) - 1;
    for (int k = 0; k < samples; ++k) {
      const double u = double(k) / (samples - 1) * segs;
      const int i = std::min(segs - 1, static_cast<int>(std::floor(u)));
      q.push_back(waypoints[i] + (waypoints[i + 1] - waypoints[i]) * (u - i));
    }
  }
  std::vector<Actuation> out;
  for (const auto& v : q) out.push_back(Actuation::from_q(v));
  return out;
}
#endif  // CTRFORCE_DEFINE_SCENARIO

/// One simulated sample with its ground truth.
struct SimulatedSample {
  double t = 0.0;
  Actuation q;
  Eigen::Matrix3Xd measured;  ///< (3, NS) with tracker noise
  /// (4, NS) measured orientations qw, qx, qy, qz (sensor to base) if the scenario writes them
  Eigen::Matrix4Xd measured_orientations;
  Eigen::Matrix3Xd true_sensors;  ///< (3, NS) noise-free
  Eigen::Vector3d true_tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_force = Eigen::Vector3d::Zero();  ///< resultant of all loads (N)
  Loads loads;
  CosseratResult truth;
  /// Tip displacement from the previous sample (m), and whether it was a snap: the stable
  /// branch the robot was on ended (its stability margin went through zero, or it folded) and
  /// the robot moved to the nearest stable equilibrium. The energy released is the ended
  /// branch's energy (here, or at its last stable point after a fold) minus the new one's (J).
  double tip_jump_m = 0.0;
  bool snapped = false;
  double snap_energy_released_j = 0.0;
};

}  // namespace ctrforce
