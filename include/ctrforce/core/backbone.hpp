// ctrforce — reading a sampled backbone (s, positions, frames) at arc lengths: where sensors sit
// (the sensing model: tracked_points; the PCS model computes the same points on its pieces).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ctrforce/core/errors.hpp"

namespace ctrforce {

/// Values sampled at s (N) (columns of p: (rows, N)) at arc length x: linear between samples,
/// clamped to the ends.
template <typename Samples>
Eigen::VectorXd at_arc_length(const Eigen::VectorXd& s, const Samples& p, double x) {
  Eigen::Index i = 0;
  while (i + 2 < s.size() && s(i + 1) < x) ++i;
  const double w = std::clamp((x - s(i)) / (s(i + 1) - s(i)), 0.0, 1.0);
  return (1 - w) * p.col(i) + w * p.col(i + 1);
}

/// Points at fractions of beta_1 on a sampled backbone: (3, fractions.size()).
inline Eigen::Matrix3Xd points_at(const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p, double beta1,
                                  const std::vector<double>& fractions) {
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(fractions.size()));
  for (std::size_t j = 0; j < fractions.size(); ++j)
    out.col(static_cast<Eigen::Index>(j)) = at_arc_length(s, p, fractions[j] * beta1);
  return out;
}

/// Rotation at arc length x on a sampled backbone (s (N), rotations R_i): slerp between the
/// samples around x (clamped to the ends).
inline Eigen::Quaterniond rotation_at(const Eigen::VectorXd& s, const std::vector<Eigen::Matrix3d>& R, double x) {
  Eigen::Index i = 0;
  while (i + 2 < s.size() && s(i + 1) < x) ++i;
  const double w = std::clamp((x - s(i)) / (s(i + 1) - s(i)), 0.0, 1.0);
  const Eigen::Quaterniond a(R[static_cast<std::size_t>(i)]), b(R[static_cast<std::size_t>(i + 1)]);
  return a.slerp(w, b).normalized();
}

/// Tracked points on a sampled backbone and the frames they turn with.
struct TrackedPoints {
  Eigen::Matrix3Xd positions;           ///< (3, K) base frame, m
  std::vector<Eigen::Matrix3d> frames;  ///< the innermost tube's material frames there (z: the tangent)
};

/// Where K sensors sit on a sampled backbone: `s` (N) arc lengths, `p` (3, N) positions, `R` (N)
/// Bishop frames, `theta1` (N) the innermost tube's twist; the sensors at `fractions` of
/// `length`, each `offsets.col(k)` (m, in the innermost tube's material frame R Rz(theta_1);
/// empty: on the backbone) from its backbone point. Positions by cubic Hermite with the tangents
/// R e3 (fourth order, as the dense output they come from), frames along the geodesic between
/// the samples turned by the interpolated twist; at or past the last sample, the last sample.
inline TrackedPoints tracked_points(const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p,
                                    const std::vector<Eigen::Matrix3d>& R, const Eigen::VectorXd& theta1, double length,
                                    const std::vector<double>& fractions, const Eigen::Matrix3Xd& offsets = {}) {
  const auto k_count = static_cast<Eigen::Index>(fractions.size());
  TrackedPoints out{Eigen::Matrix3Xd(3, k_count), std::vector<Eigen::Matrix3d>(fractions.size())};
  const Eigen::Index n = s.size();
  if (offsets.cols() != 0 && offsets.cols() != k_count)
    throw InputError("tracked_points: " + std::to_string(offsets.cols()) + " offsets for " + std::to_string(k_count) +
                     " sensors");
  for (Eigen::Index k = 0; k < k_count; ++k) {
    const double x = fractions[static_cast<std::size_t>(k)] * length;
    Eigen::Index i = 0;
    while (i + 2 < n && s(i + 1) < x) ++i;
    const auto a = static_cast<std::size_t>(i), b = a + 1;
    const double h = s(i + 1) - s(i), u = std::clamp((x - s(i)) / h, 0.0, 1.0);
    const double h00 = (1 + 2 * u) * (1 - u) * (1 - u), h10 = u * (1 - u) * (1 - u);
    const double h01 = u * u * (3 - 2 * u), h11 = u * u * (u - 1);
    out.positions.col(k) = h00 * p.col(i) + h10 * h * R[a].col(2) + h01 * p.col(i + 1) + h11 * h * R[b].col(2);
    const double th = (1 - u) * theta1(i) + u * theta1(i + 1);
    const Eigen::Quaterniond qa(R[a]), qb(R[b]);
    out.frames[static_cast<std::size_t>(k)] =
        qa.slerp(u, qb).normalized().toRotationMatrix() * Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ());
    if (offsets.cols() > 0) out.positions.col(k) += out.frames[static_cast<std::size_t>(k)] * offsets.col(k);
  }
  return out;
}

}  // namespace ctrforce
