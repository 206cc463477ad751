// ctrforce — the iekf's contact prior for located loads (`--forces free[:K]`, `--forces patch`;
// contact_friction = mu): tissue pressing on the robot's body pushes normal to the backbone,
// and friction adds at most about mu times that along it. The sensors barely see a force along
// a nearly straight stretch of backbone (it bends nothing), so without a prior that component
// wandered with the noise: an 8 mN load sliding along the body came back 45-90 % off, most of
// it along the backbone. Per located load k with unit tangent t_k (at the prior's place), a
// pseudo-measurement t_k . F_k = 0 of variance
//   sigma_k^2 = mu^2 E|F_n|^2 = mu^2 (|F_n|^2 + tr((I - t_k t_k^T) P_kk))   (F_n: the prior
// mean's normal part), weighted by
//   - |F_n|^2 / E|F_n|^2, how clearly there is a contact: a force not told from zero has no
//     friction bound (before an onset it would pin the tangential variance, and the onset's
//     force along the backbone then came back slowly);
//   - the force prior's fade (force_prior.hpp) where the sensors see along t_k: a 60 mN
//     contact bends the robot enough that its force along the backbone (0.24 of it in the
//     tracking scenario) comes from the data;
//   - nothing within kTipZone of the tip: the tip's contact pushes along the axis as readily as
//     across it.
// The iekf skips it at a jump (the innovation gate fired): the prior's place and force are
// then not the contact's.
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/force_prior.hpp"

namespace ctrforce {

struct ContactPrior {
  /// Fraction of the length at the tip over which the prior fades to nothing.
  static constexpr double kTipZone = 0.05;

  /// Adds the prior's information to `ridge` (the force prior's, load states x load states):
  /// per load k (its force states 3k..3k+2) with unit tangent `tangents.col(k)` at the
  /// fraction `where[k]` of the length, from the prior mean x and covariance P, with the
  /// sample's information HtH (load states).
  static void add_to(Eigen::MatrixXd& ridge, double mu, const Eigen::Matrix3Xd& tangents,
                     const std::vector<double>& where, const Eigen::VectorXd& x, const Eigen::MatrixXd& P,
                     const Eigen::MatrixXd& HtH);

  /// The prior's weight (1/N^2) along the tangent for one load (0: none).
  static double weight(double mu, const Eigen::Vector3d& t, double where, const Eigen::Vector3d& F,
                       const Eigen::Matrix3d& P, const Eigen::Matrix3d& HtH);
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_CONTACT_PRIOR)
CTRFORCE_INLINE double ContactPrior::weight(double mu, const Eigen::Vector3d& t, double where, const Eigen::Vector3d& F,
                                            const Eigen::Matrix3d& P, const Eigen::Matrix3d& HtH) {
  const double tip = std::clamp((1.0 - where) / kTipZone, 0.0, 1.0);
  if (!(mu > 0.0) || !(tip > 0.0)) return 0.0;
  const Eigen::Matrix3d normal = Eigen::Matrix3d::Identity() - t * t.transpose();
  const double known = (normal * F).squaredNorm(), spread = (normal * P).trace();
  const double s2 = mu * mu * (known + spread);
  if (!(s2 > 0.0)) return 0.0;
  const double seen = t.dot(HtH * t) * s2 / ForcePrior::kSeenScale;
  const double fade = 1.0 / ((1.0 + seen * seen) * (1.0 + seen * seen));
  return tip * fade * (known / (known + spread)) / s2;
}

CTRFORCE_INLINE void ContactPrior::add_to(Eigen::MatrixXd& ridge, double mu, const Eigen::Matrix3Xd& tangents,
                                          const std::vector<double>& where, const Eigen::VectorXd& x,
                                          const Eigen::MatrixXd& P, const Eigen::MatrixXd& HtH) {
  for (Eigen::Index k = 0; k < tangents.cols(); ++k) {
    const Eigen::Vector3d t = tangents.col(k);
    const auto i = 3 * k;
    const double w =
        weight(mu, t, where[static_cast<std::size_t>(k)], x.segment<3>(i), P.block<3, 3>(i, i), HtH.block<3, 3>(i, i));
    if (w > 0.0) ridge.block<3, 3>(i, i).noalias() += w * t * t.transpose();
  }
}
#endif

}  // namespace ctrforce
