// ctrforce — what an estimate of a line load (`--forces line[:K]`, pcs/load_basis.hpp) reports:
// its resultant, where it acts, and its per-length profile at the basis nodes, each with its
// 1-sigma from the coefficients' covariance. The centroid is the arc length s_c at which the
// resultant R acts along itself: s_c = m . R / |R|^2 with m = sum_j s_j c_j the load's first
// moment (s_j: each basis function's centroid), linearised for its band. A load too small to
// tell from zero has no place: its band is as wide as a location's widest prior.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/pcs/load_basis.hpp"

namespace ctrforce {

struct LineLoadEstimate {
  /// The widest band of the centroid, as a fraction of the robot's length (a location uniform
  /// over the robot has 0.29): ObserverOptions::kMaxLocationStd.
  static constexpr double kMaxCentroidStd = 0.3;

  Eigen::Vector3d resultant = Eigen::Vector3d::Zero();      ///< N, world frame
  Eigen::Vector3d resultant_std = Eigen::Vector3d::Zero();  ///< N (zeros without a covariance)
  double centroid = 0.0, centroid_std = 0.0;                ///< m from the base, along the backbone
  Eigen::VectorXd node_s;                                   ///< (K) the nodes' arc lengths, m
  Eigen::Matrix3Xd profile;                                 ///< (3, K) the load per length at the nodes, N/m

  bool empty() const { return node_s.size() == 0; }

  /// From the coefficients (3, K) and their covariance (3 K, 3 K; or empty) on a robot of
  /// length `length` (m).
  static LineLoadEstimate of(const pcs::LoadBasis& basis, double length, const Eigen::Matrix3Xd& coefficients,
                             const Eigen::MatrixXd& covariance);
  /// A uniform patch (estimator/load_patch.hpp): resultant F, centroid s_c and extent e (m),
  /// `covariance` of [F; s_c; e] (5, 5; or empty); the profile is F / e at both ends.
  static LineLoadEstimate patch(const Eigen::Vector3d& F, double s_c, double e, const Eigen::MatrixXd& covariance,
                                double length) {
    LineLoadEstimate out;
    out.resultant = F;
    out.centroid = s_c;
    out.centroid_std = kMaxCentroidStd * length;
    if (covariance.rows() == 5) {
      out.resultant_std = covariance.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
      out.centroid_std = std::min(out.centroid_std, std::sqrt(std::max(0.0, covariance(3, 3))));
    }
    out.node_s = Eigen::Vector2d(s_c - 0.5 * e, s_c + 0.5 * e);
    out.profile = (F / std::max(e, 1e-12)).replicate(1, 2);
    return out;
  }
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_ESTIMATOR)
CTRFORCE_INLINE LineLoadEstimate LineLoadEstimate::of(const pcs::LoadBasis& basis, double length,
                                                      const Eigen::Matrix3Xd& coefficients,
                                                      const Eigen::MatrixXd& covariance) {
  LineLoadEstimate e;
  const int K = basis.functions();
  const Eigen::VectorXd s = basis.centroids * length;
  e.node_s = Eigen::Map<const Eigen::VectorXd>(basis.node_fractions.data(), K) * length;
  e.profile = coefficients * (basis.widths * length).cwiseInverse().asDiagonal();
  e.resultant = coefficients.rowwise().sum();
  const Eigen::Vector3d moment = coefficients * s;
  const double R2 = e.resultant.squaredNorm(), widest = kMaxCentroidStd * length;
  e.centroid = R2 > 0.0 ? std::clamp(moment.dot(e.resultant) / R2, 0.0, length) : 0.5 * length;
  e.centroid_std = widest;
  if (covariance.rows() != 3 * K) return e;
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(3, 3 * K);  // d R / d c
  Eigen::VectorXd g(3 * K);                               // d s_c / d c
  for (int j = 0; j < K; ++j) {
    sum.middleCols<3>(3 * j).setIdentity();
    if (R2 > 0.0) g.segment<3>(3 * j) = (s(j) * e.resultant + moment - 2.0 * e.centroid * e.resultant) / R2;
  }
  e.resultant_std = (sum * covariance * sum.transpose()).diagonal().cwiseMax(0.0).cwiseSqrt();
  if (R2 > 0.0) e.centroid_std = std::min(widest, std::sqrt(std::max(0.0, g.dot(covariance * g))));
  return e;
}
#endif

}  // namespace ctrforce
