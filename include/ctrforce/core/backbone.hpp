// ctrforce — reading a sampled backbone (s, positions) at arc lengths: where sensors sit.
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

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

}  // namespace ctrforce
