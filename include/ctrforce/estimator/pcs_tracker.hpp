// ctrforce — the PCS model evaluated along a sample stream: warm starts of the Fig. 3 fixed
// point (first-order predicted force points, the chord of the last linearisation) and a
// continuation from the last converged evaluation when a start fails. Shared by every
// estimation method.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/pcs/model.hpp"
#include "ctrforce/solver/continuation.hpp"

namespace ctrforce {

/// Which sample an evaluation belongs to (named in errors; formatted only then).
struct SampleId {
  long sample = 0;
  double t = 0.0;
  std::string describe() const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_PCS_TRACKER)
CTRFORCE_INLINE std::string SampleId::describe() const {
  std::ostringstream os;
  os.precision(3);
  os << "sample " << sample << " (t = " << t << ")";
  return os.str();
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_PCS_TRACKER

class PcsTracker {
 public:
  explicit PcsTracker(PcsModel model) : model_(std::move(model)) { reset(); }

  const PcsModel& model() const { return model_; }

  /// Move the forces to other fractions of beta_1 (an estimator locating its contacts); the
  /// warm starts stay (they are first-order guesses).
  void set_force_fractions(const std::vector<double>& fractions) {
    if (fractions != model_.force_fractions()) model_ = model_.with_force_fractions(fractions);
  }

  void reset();

  /// Keep the linearisation's chord and force-point Jacobians for warm starts.
  void set_linearisation(const PcsJacobians& J);

  /// Force-point derivatives w.r.t. the forces (stacked) and proximal torsions for predict()
  /// (methods with analytic tangents; no chord).
  void set_prediction(const Eigen::MatrixXd& J_forcepoints_F, const Eigen::MatrixXd& J_forcepoints_tau) {
    J_F_ = J_forcepoints_F;
    J_tau_ = J_forcepoints_tau;
  }
  /// A chord (I - d xi/dP)^{-1} for the fixed point (simplified Newton with Broyden updates).
  void set_chord(const Eigen::MatrixXd& chord) { chord_ = chord; }
  bool has_chord() const { return chord_.rows() == 3 * model_.point_count() && chord_.rows() > 0; }
  const Eigen::MatrixXd* chord() const { return has_chord() ? &chord_ : nullptr; }
  /// Fixed-point iterations of the last converged evaluation.
  int last_iterations() const { return last_iterations_; }

  /// First-order prediction of the force points (a guess for the fixed point only) for a
  /// change of the actuation, the forces (N, stacked) and the proximal torsions.
  void predict(const Eigen::VectorXd& dq, const Eigen::VectorXd& dF, const Eigen::VectorXd& dtau);

  /// Guess state, saved and restored around trial evaluations.
  const Eigen::Matrix3Xd& force_point_guess() const { return P_; }
  void set_force_point_guess(const Eigen::Matrix3Xd& P) { P_ = P; }

  /// The model at (q, F, tau0), warm-started; ConvergenceError naming `where` and the forces
  /// when no start reaches the fixed point.
  /// `tolerance` > 0: the fixed point's (m) instead of the model's option. `max_sweeps` > 0:
  /// a trial point the caller can do without (bounded effort, no continuation).
  PcsState evaluate(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0, const SampleId& where,
                    double tolerance = -1.0, int max_sweeps = -1);

  /// Dense backbone at (q, F, tau0) from the current guess (`fractions`: the forces there
  /// instead of at the model's locations).
  PcsState shape(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                 const std::vector<double>* fractions = nullptr) const {
    if (fractions) return model_.with_force_fractions(*fractions).evaluate(q, F, tau0, &P_, true, &chord_);
    return model_.evaluate(q, F, tau0, &P_, true, &chord_);
  }

 private:
  static bool ok(const PcsState& st) { return st.converged && st.tau_L.allFinite(); }

  /// Large loads: the fixed point at (q, F, tau0) can fail from any single start although the
  /// model has an equilibrium there and on the way. Continue the force points from the last
  /// converged evaluation along the straight line in (q, F, tau0).
  PcsState homotopy(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0) const;

  PcsModel model_;
  Eigen::Matrix3Xd P_;  // force-point guess for the next evaluation
  Eigen::MatrixXd chord_, J_F_, J_tau_, J_q_;
  Actuation anchor_q_;  // the last converged evaluation (continuation start)
  Eigen::Matrix3Xd anchor_F_, anchor_P_;
  Eigen::VectorXd anchor_tau_;
  int last_iterations_ = 0;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_PCS_TRACKER)
CTRFORCE_INLINE void PcsTracker::reset() {
  P_.resize(3, 0);
  anchor_P_.resize(3, 0);
  chord_.resize(0, 0);
  J_F_.resize(0, 0);
  J_tau_.resize(0, 0);
  J_q_.resize(0, 0);
}

CTRFORCE_INLINE void PcsTracker::set_linearisation(const PcsJacobians& J) {
  chord_ = J.fixed_point_inverse;
  J_F_ = J.J_forcepoints_F;
  J_tau_ = J.J_forcepoints_tau;
  J_q_ = J.J_forcepoints_q;
}

CTRFORCE_INLINE void PcsTracker::predict(const Eigen::VectorXd& dq, const Eigen::VectorXd& dF,
                                         const Eigen::VectorXd& dtau) {
  if (!P_.cols()) return;
  Eigen::VectorXd dP = Eigen::VectorXd::Zero(P_.size());
  if (dq.size() && J_q_.cols() == dq.size()) dP += J_q_ * dq;
  if (dF.size() && J_F_.cols() == dF.size()) dP += J_F_ * dF;
  if (dtau.size() && J_tau_.cols() == dtau.size()) dP += J_tau_ * dtau;
  if (dP.allFinite()) P_ += Eigen::Map<const Eigen::Matrix3Xd>(dP.data(), 3, P_.cols());
}

CTRFORCE_INLINE PcsState PcsTracker::evaluate(const Actuation& q, const Eigen::Matrix3Xd& F,
                                              const Eigen::VectorXd& tau0, const SampleId& where, double tolerance,
                                              int max_sweeps) {
  PcsState st = model_.evaluate(q, F, tau0, P_.cols() ? &P_ : nullptr, false, &chord_, tolerance, max_sweeps);
  if (!ok(st) && max_sweeps <= 0 && anchor_P_.cols() == model_.point_count() && model_.point_count() > 0)
    st = homotopy(q, F, tau0);
  if (!ok(st)) {
    std::ostringstream os;
    os.precision(3);
    os << where.describe() << ": PCS fixed point did not converge (change " << st.fixed_point_change << " m after "
       << st.fixed_point_iterations << " iterations); estimated forces "
       << detail::format_vector(Eigen::Map<const Eigen::VectorXd>(F.data(), F.size()));
    throw ConvergenceError(os.str(), st.fixed_point_change, st.fixed_point_iterations);
  }
  P_ = st.force_points;
  last_iterations_ = st.fixed_point_iterations;
  anchor_q_ = q;
  anchor_F_ = F;
  anchor_tau_ = tau0;
  anchor_P_ = P_;
  return st;
}

CTRFORCE_INLINE PcsState PcsTracker::homotopy(const Actuation& q, const Eigen::Matrix3Xd& F,
                                              const Eigen::VectorXd& tau0) const {
  const Eigen::VectorXd q0 = anchor_q_.q(), dq = q.q() - q0;
  const int n = model_.robot().tube_count();
  PcsState last;
  auto at = [&](double l, Eigen::VectorXd& x) {
    const Eigen::Matrix3Xd P = Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, x.size() / 3);
    last = model_.evaluate(Actuation::from_q(q0 + l * dq, n), anchor_F_ + l * (F - anchor_F_),
                           anchor_tau_ + l * (tau0 - anchor_tau_), &P, false, nullptr);
    if (!ok(last)) return false;
    x = Eigen::Map<const Eigen::VectorXd>(last.force_points.data(), last.force_points.size());
    return true;
  };
  solver::ContinuationOptions co;
  co.growth = 1.0;   // equal steps, ...
  co.shrink = 0.25;  // ... 4 of them, then 16
  co.min_step = 1.0 / 16 - 1e-12;
  co.max_steps = 24;
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(anchor_P_.data(), anchor_P_.size());
  const solver::ContinuationSummary s = solver::continuation(at, x, co);
  if (!s.converged) last.converged = false;
  return last;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_PCS_TRACKER

}  // namespace ctrforce
