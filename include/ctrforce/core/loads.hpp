// ctrforce — external loads: point forces and uniform distributed forces, world (= base)
// frame, N and N/m. No external moments (paper assumption A3).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"

namespace ctrforce {

/// A point force `force_world` (N, world frame) at arc length `s` (m).
struct PointForce {
  double s = 0.0;
  Eigen::Vector3d force_world = Eigen::Vector3d::Zero();
};

/// A uniform force per length `force_per_length_world` (N/m, world frame) on [s_begin, s_end].
struct DistributedForce {
  double s_begin = 0.0;
  double s_end = 0.0;
  Eigen::Vector3d force_per_length_world = Eigen::Vector3d::Zero();
};

struct Loads {
  std::vector<PointForce> point_forces;
  std::vector<DistributedForce> distributed_forces;

  static Loads none() { return {}; }
  /// A single force at the tip s = robot_length_m.
  static Loads tip(const Eigen::Vector3d& force_world, double robot_length_m);

  bool empty() const { return point_forces.empty() && distributed_forces.empty(); }

  /// Every load multiplied by `factor` (load continuation).
  Loads scaled(double factor) const;

  /// Arc lengths where the internal force jumps or kinks (ODE restarts there).
  std::vector<double> breakpoints() const;
  /// The same into `out` (cleared first), reusing its storage.
  void breakpoints_into(std::vector<double>& out) const;

  /// Internal force n(s) (N, world frame) carried across the cross-section at s: the sum of
  /// all loads distal to s (Rucker 2010: n' = -f, n(L) = tip force). Point forces at exactly s
  /// count as distal (the value on the proximal side of a jump).
  Eigen::Vector3d internal_force(double s) const;

  /// Throws InputError if a value is not finite or a location is outside [0, robot_length].
  void validate(double robot_length_m, const std::string& source = "loads") const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_LOADS)
CTRFORCE_INLINE Loads Loads::tip(const Eigen::Vector3d& force_world, double robot_length_m) {
  Loads l;
  l.point_forces.push_back({robot_length_m, force_world});
  return l;
}

CTRFORCE_INLINE Loads Loads::scaled(double factor) const {
  Loads out = *this;
  for (auto& f : out.point_forces) f.force_world *= factor;
  for (auto& d : out.distributed_forces) d.force_per_length_world *= factor;
  return out;
}

CTRFORCE_INLINE std::vector<double> Loads::breakpoints() const {
  std::vector<double> b;
  breakpoints_into(b);
  return b;
}

CTRFORCE_INLINE void Loads::breakpoints_into(std::vector<double>& out) const {
  out.clear();
  for (const auto& f : point_forces) out.push_back(f.s);
  for (const auto& d : distributed_forces) {
    out.push_back(d.s_begin);
    out.push_back(d.s_end);
  }
}

CTRFORCE_INLINE Eigen::Vector3d Loads::internal_force(double s) const {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (const auto& f : point_forces)
    if (f.s >= s) n += f.force_world;
  for (const auto& d : distributed_forces) {
    const double a = std::max(s, d.s_begin);
    if (d.s_end > a) n += (d.s_end - a) * d.force_per_length_world;
  }
  return n;
}

CTRFORCE_INLINE void Loads::validate(double robot_length_m, const std::string& source) const {
  const double tol = 1e-12 * std::max(1.0, robot_length_m);
  for (std::size_t k = 0; k < point_forces.size(); ++k) {
    const auto& f = point_forces[k];
    const std::string name = source + ": point force " + std::to_string(k + 1);
    if (!std::isfinite(f.s) || !f.force_world.allFinite()) throw InputError(name + " has a non-finite value");
    if (f.s < 0.0 || f.s > robot_length_m + tol)
      throw InputError(name + " at s = " + Robot::num(f.s) + " is outside the robot [0, " + Robot::num(robot_length_m) +
                       "] m");
  }
  for (std::size_t k = 0; k < distributed_forces.size(); ++k) {
    const auto& d = distributed_forces[k];
    const std::string name = source + ": distributed force " + std::to_string(k + 1);
    if (!std::isfinite(d.s_begin) || !std::isfinite(d.s_end) || !d.force_per_length_world.allFinite())
      throw InputError(name + " has a non-finite value");
    if (d.s_begin < 0.0 || d.s_end > robot_length_m + tol || d.s_end < d.s_begin)
      throw InputError(name + " on [" + Robot::num(d.s_begin) + ", " + Robot::num(d.s_end) +
                       "] must satisfy 0 <= s0 <= s1 <= robot length " + Robot::num(robot_length_m));
  }
}
#endif  // CTRFORCE_DEFINE_LOADS

}  // namespace ctrforce
