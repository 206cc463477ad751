// ctrforce — one iekf sample's MAP problem and its minimisation: the cost
//   |x - x_prior|^2_{P^-1} + |r(F, tau0)|^2 + |tau_L / torsion_scale|^2 + F^T W F
// (W the force prior's weight, estimator/force_prior.hpp) by Gauss-Newton in information form,
// the torsion Newton step folded in through the reduced linearisation, with a trust region
// (solver/damped_step.hpp) and step shortening where a step finds no equilibrium or raises
// the cost.
#pragma once

#include <algorithm>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/estimator/iekf_model.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/solver/damped_step.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

/// An iterate of the MAP problem: forces (and rates), torsions, the evaluation there, its cost.
struct MapIterate {
  Eigen::VectorXd x, tau;
  PcsState st;
  double cost = 0.0;
};

class MapSolve {
 public:
  /// Step shortenings (x 1/4 each) before an iteration gives up and keeps its iterate.
  static constexpr int kMaxShortenings = 6;
  /// Cost increase still accepted (the cost is chi-square-like, O(measurements); this is far
  /// below its spread and above the fixed point's rounding at IekfModel::kFixedPointFraction).
  static constexpr double kCostSlack = 1e-3;
  /// Fixed-point sweeps a trial step may take: one without a quick equilibrium is shortened
  /// (the start of a log takes wild first steps under the wide initial prior).
  static constexpr int kTrialSweeps = 40;

  /// The problem at one sample (every argument kept by reference): the prior mean x_prior and
  /// information P_inv, the force prior's weight `ridge` (3 NF, 3 NF), the whitened residual.
  MapSolve(const ObserverOptions& options, IekfModel& model, PcsTracker& tracker, const SampleId& where,
           const Actuation& q, const WhitenedResidual& residual, const Eigen::VectorXd& x_prior,
           const Eigen::MatrixXd& P_inv, const Eigen::MatrixXd& ridge)
      : opt_(options),
        model_(model),
        tracker_(tracker),
        where_(where),
        q_(q),
        residual_(residual),
        x_prior_(x_prior),
        P_inv_(P_inv),
        ridge_(ridge) {}

  /// The information matrix A = P^-1 + H^T H + ridge of `lin` (A: its storage), factored into `info`.
  void information(const ReducedLinearisation& lin, Eigen::MatrixXd& A, solver::SpdFactor& info) const {
    const auto f = lin.HtH.rows();
    A = P_inv_;
    A.topLeftCorner(f, f) += lin.HtH + ridge_;
    if (!info.compute_in_place(A))
      throw ConvergenceError(where_.describe() + ": information matrix lost definiteness", 0, 0);
  }

  double cost(const Eigen::VectorXd& x, const Eigen::VectorXd& r, const PcsState& s) const {
    const auto f = ridge_.rows();
    const Eigen::VectorXd d = x - x_prior_;
    const double torsion = s.tau_L.squaredNorm() / (opt_.torsion_scale * opt_.torsion_scale);
    return d.dot(P_inv_ * d) + r.squaredNorm() + torsion + x.head(f).dot(ridge_ * x.head(f));
  }

  /// Gauss-Newton from `it` (its cost set) until the linear model predicts the step or no step
  /// is accepted; `lin` is re-linearised on the way and `info` holds the factor of the
  /// information matrix at the final `lin` (factored there when `info_current` is false).
  void iterate(MapIterate& it, ReducedLinearisation& lin, bool info_current, Eigen::MatrixXd& A,
               solver::SpdFactor& info, solver::DampedStep& damped, ForceUncertainty& u) const;

 private:
  const ObserverOptions& opt_;
  IekfModel& model_;
  PcsTracker& tracker_;
  const SampleId& where_;
  const Actuation& q_;
  const WhitenedResidual& residual_;
  const Eigen::VectorXd& x_prior_;
  const Eigen::MatrixXd& P_inv_;
  const Eigen::MatrixXd& ridge_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_MAP_SOLVE)
CTRFORCE_INLINE void MapSolve::iterate(MapIterate& it, ReducedLinearisation& lin, bool info_current, Eigen::MatrixXd& A,
                                       solver::SpdFactor& info, solver::DampedStep& damped, ForceUncertainty& u) const {
  const auto f = ridge_.rows();
  Eigen::VectorXd &x = it.x, &tau = it.tau;
  for (int iter = 0; iter < opt_.iterations; ++iter) {
    // IEKF step (information form): the minimum of the cost linearised at x,
    //   x+ = x_prior + A^-1 (H^T (r~ - H (x_prior - x)) - ridge F_prior).
    if (!info_current) information(lin, A, info);
    info_current = true;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(x.size());
    b.head(f).noalias() = lin.H.transpose() * (lin.r - lin.H * (x_prior_ - x).head(f));
    b.head(f).noalias() -= ridge_ * x_prior_.head(f);
    Eigen::VectorXd dx = info.solve(b) + (x_prior_ - x);
    // Trust region: far from the data (the first samples, model error) the linearisation can
    // point at forces on another equilibrium branch; walk there in bounded steps instead,
    // damped (the weakly seen directions shortened first), not scaled (solver/damped_step.hpp).
    const double biggest = dx.head(f).lpNorm<Eigen::Infinity>();
    const bool clipped = opt_.iteration_force_step > 0 && biggest > opt_.iteration_force_step;
    if (clipped) {
      Eigen::MatrixXd Af = P_inv_;  // the information matrix (info holds only its factor)
      Af.topLeftCorner(f, f) += lin.HtH + ridge_;
      const Eigen::VectorXd g = -(Af * dx);
      dx = damped(Af, g, static_cast<int>(f), opt_.iteration_force_step);
    }
    bool accepted = false, converged = false;
    double lambda = 4.0;
    for (int shorten = 0; shorten <= kMaxShortenings && !accepted; ++shorten) {
      lambda *= 0.25;
      Eigen::VectorXd xt = x + lambda * dx;
      model_.bound(xt, q_);  // located forces stay on the robot
      const Eigen::VectorXd taut = tau - lambda * (lin.torsion_offset + lin.torsion_gain * dx.head(f));
      PcsState trial;
      const Eigen::Matrix3Xd guess = tracker_.force_point_guess();
      ++u.evaluations;
      try {
        tracker_.predict({}, (xt - x).head(f), taut - tau);
        trial = model_.evaluate(tracker_, where_, q_, xt, taut, kTrialSweeps);
      } catch (const ConvergenceError&) {
        tracker_.set_force_point_guess(guess);
        continue;
      }
      model_.refresh_chord(tracker_, q_, xt, taut, trial);
      const Eigen::VectorXd rt = residual_.at(trial);
      const double Jt = cost(xt, rt, trial);
      if (!(Jt <= it.cost + kCostSlack)) continue;
      accepted = true;
      // How well the linear model predicted the new point: when it did, a further
      // Gauss-Newton step would be negligible (converged without another linearisation).
      const Eigen::VectorXd predicted = lin.r - lin.H * (xt - x).head(f);
      const double mismatch = std::max((rt - predicted).lpNorm<Eigen::Infinity>(),
                                       trial.tau_L.lpNorm<Eigen::Infinity>() / opt_.torsion_scale);
      x = xt;
      tau = taut;
      it.st = trial;
      it.cost = Jt;
      converged = !clipped && lambda == 1.0 && mismatch < opt_.iteration_tolerance;
    }
    if (!accepted || converged) break;
    const long whitened = lin.whitened;  // by this sample's residual: the noise chosen then
    lin = model_.linearise(tracker_, q_, x, tau, it.st, residual_, u.linearisations);
    lin.sample = where_.sample;
    lin.whitened = whitened;
    info_current = false;
  }
  if (!info_current) information(lin, A, info);
}
#endif

}  // namespace ctrforce
