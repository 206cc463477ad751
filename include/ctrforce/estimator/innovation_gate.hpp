// ctrforce — the iekf's innovation statistics and gate. The normalised innovation squared per
// measurement at the prior, nu^T S^-1 nu / m with S = H P H^T + I (whitened), by Woodbury from
// the information matrix A (the forces' marginal posterior depends only on their marginal
// prior, so the rate states drop out):
//   nu^T S^-1 nu = |nu|^2 - b^T A^-1 b,  b = [H^T nu; 0].
// Above the gate the random-walk prior is too confident for what happened (a contact onset or
// release): the factor on the prior covariance that makes the innovation plausible (NIS = 1),
// so that the update follows the jump at once instead of with a Kalman lag.
#pragma once

#include <algorithm>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

struct InnovationGate {
  /// Largest factor the gate scales the prior covariance by.
  static constexpr double kMaxPriorScale = 1e6;

  double nis = 0.0;    ///< normalised innovation squared per measurement at the prior
  double scale = 1.0;  ///< the factor on the prior covariance (1: the gate did not fire)

  /// At linearisation `lin` with prior information P_inv, the force prior's weight `ridge` and
  /// `info` the factor of A = P_inv + [HtH + ridge, 0; 0, 0]; `gate` (0: off) the NIS above
  /// which the prior is widened.
  static InnovationGate at(const ReducedLinearisation& lin, const Eigen::MatrixXd& P_inv, const Eigen::MatrixXd& ridge,
                           const solver::SpdFactor& info, double gate);
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_INNOVATION_GATE)
CTRFORCE_INLINE InnovationGate InnovationGate::at(const ReducedLinearisation& lin, const Eigen::MatrixXd& P_inv,
                                                  const Eigen::MatrixXd& ridge, const solver::SpdFactor& info,
                                                  double gate) {
  const auto f = lin.HtH.rows();
  const Eigen::VectorXd& nu = lin.r;
  Eigen::VectorXd b = Eigen::VectorXd::Zero(P_inv.rows());
  b.head(f).noalias() = lin.H.transpose() * nu;
  const double m = static_cast<double>(nu.size()), nn = nu.squaredNorm();
  auto nis_from = [&](const solver::SpdFactor& factor) { return std::max(0.0, nn - b.dot(factor.solve(b))) / m; };
  InnovationGate out;
  out.nis = nis_from(info);
  if (!(gate > 0.0) || !(out.nis > gate)) return out;
  double value = out.nis;
  for (int k = 0; k < 4 && value > 1.0 && out.scale < kMaxPriorScale; ++k) {
    out.scale = std::min(out.scale * value, kMaxPriorScale);
    Eigen::MatrixXd A = P_inv / out.scale;
    A.topLeftCorner(f, f) += lin.HtH + ridge;
    const solver::SpdFactor factor(A);
    if (!factor.ok()) break;  // the scale reached so far
    value = nis_from(factor);
  }
  return out;
}
#endif

}  // namespace ctrforce
