// ctrforce — reading a sampled backbone (s, positions) at arc lengths: where sensors sit.
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Core>

namespace ctrforce {

/// Position on a sampled backbone (s (N), positions (3, N)) at arc length x (linear between
/// samples, clamped to the ends).
inline Eigen::Vector3d at_arc_length(const Eigen::VectorXd& s, const Eigen::Matrix3Xd& p, double x) {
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

}  // namespace ctrforce
