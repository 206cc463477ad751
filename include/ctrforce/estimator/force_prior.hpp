// ctrforce — the iekf's F = 0 force prior (force_prior_std = s) as an information matrix on
// the forces, per direction of the force space given a sample's information HtH (eigenvalues
// lambda):
// - where the sensors barely see (lambda s^2 << 1: equivalent force sets, the axial force of a
//   tip sensor) the full 1/s^2, so that model error cannot drive the forces there;
// - where they see, the weight fades ((1 + (lambda s^2 / kSeenScale)^2)^-2) to the one that
//   holds the stationary prior N(0, s^2) of the random walk (q = omega_F^2 dt):
//   q / (s^2 (s^2 + q)), from 1/s^2 = 1/(s^2 + q) + w with no data. The full weight at every
//   sample would shrink each force by w / (w + lambda) (17-34 % in the experiment analogue)
//   and its error bars with it.
// Until an update succeeds (not anchored), the full prior in every direction: the first sample
// has nothing else to hold it, and a start from a wrong combination of forces would persist.
#pragma once

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

class ForcePrior {
 public:
  /// The full prior fades out where a sample's information times s^2 passes this (the weak
  /// directions of three point forces for a distributed load: 1e-6; the seen directions of a
  /// hung weight in the experiment analogue: 2-5, where it is 1e-7 of full).
  static constexpr double kSeenScale = 0.1;

  /// The weight (3 NF, 3 NF), 1/N^2, of a sample of length dt (s) at force intensity omega_F
  /// (N/sqrt(s)) with prior std s (N; 0: none) and linearisation `lin`. The part from HtH is
  /// kept while the tangents are (it costs a factorisation of an f x f matrix).
  /// With located forces (lin has their arc lengths' columns after the forces') the weight is
  /// on the first `force_states` (3 NF) only, zero on the rest.
  Eigen::MatrixXd weight(double s, double omega_F, double dt, bool anchored, const ReducedLinearisation& lin,
                         Eigen::Index force_states = -1);

  void reset() { *this = ForcePrior{}; }

 private:
  Eigen::MatrixXd weight_;  // the part from HtH, and the tangents it was made from
  long tangents_ = -1;
  bool anchored_ = false;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_FORCE_PRIOR)
CTRFORCE_INLINE Eigen::MatrixXd ForcePrior::weight(double s, double omega_F, double dt, bool anchored,
                                                   const ReducedLinearisation& lin, Eigen::Index force_states) {
  const auto all = lin.HtH.rows(), f = force_states < 0 ? all : force_states;
  const auto HtH = lin.HtH.topLeftCorner(f, f);  // a view, no copy
  const double s2 = s * s, q = omega_F * omega_F * dt;
  if (!(s2 > 0.0)) return Eigen::MatrixXd::Zero(all, all);
  const double held = anchored && q > 0.0 ? q / (s2 * (s2 + q)) : 0.0;
  auto with_held = [&] {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(all, all);
    out.topLeftCorner(f, f) = weight_;
    out.diagonal().head(f).array() += held;
    return out;
  };
  // Kept with the tangents (they also fix the noise H is whitened by).
  if (tangents_ == lin.id && anchored_ == anchored && weight_.rows() == f) return with_held();
  tangents_ = lin.id;
  anchored_ = anchored;
  if (!anchored) {
    weight_ = Eigen::MatrixXd::Identity(f, f) / s2;
  } else {
    // (I + M^2)^-2 with M = HtH s^2 / kSeenScale: 1 where the sensors barely see, x^-4 (x the
    // eigenvalue of M) where they see; one Cholesky and two products instead of an
    // eigendecomposition (at 150 forces that is a solve's cost, at every new linearisation).
    const Eigen::MatrixXd M = HtH * (s2 / kSeenScale);
    Eigen::MatrixXd B = Eigen::MatrixXd::Identity(f, f);
    B.noalias() += M * M;
    solver::SpdFactor factor;
    Eigen::MatrixXd Binv;
    if (factor.compute_in_place(B)) {
      factor.take_inverse(Binv);
    } else {  // conditioned beyond the factor (x above 1e8): the same function by eigenvalues
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
      const Eigen::VectorXd d = (1.0 + es.eigenvalues().array().square()).inverse().matrix();
      Binv = es.eigenvectors() * d.asDiagonal() * es.eigenvectors().transpose();
    }
    weight_.noalias() = Binv * Binv * (1.0 / s2);
  }
  return with_held();
}
#endif

}  // namespace ctrforce
