// ctrforce — the paper's switched stochastic observer (eq. 18, Theorem 3) as one estimation
// method: per-mode gains, the sampled linearly implicit update with the nonlinear innovation,
// and an adaptive trust region on the force step. See estimator.hpp for the equations.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/kpcs_mode.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

class KpcsObserver final : public EstimationMethod {
 public:
  /// Smallest trust radius, as a fraction of max_force_step.
  static constexpr double kMinRadiusFraction = 1.0 / 1024;
  /// Shorter retries of one sample's step before it is held (radius 0) or accepted as is.
  static constexpr int kHoldAfterTries = 4, kMaxTries = 8;

  KpcsObserver(const ObserverOptions& options, int forces, int tubes, int sensors)
      : opt_(options), nf_(forces), n_(tubes), ns_(sensors) {}

  const ObserverMode* mode() const override { return &mode_; }
  Eigen::Matrix3Xd forces() const override {
    return Eigen::Map<const Eigen::Matrix3Xd>(z_.data(), 3, nf_) * opt_.force_scale;
  }
  Eigen::VectorXd tau0() const override { return z_.tail(n_); }

  /// Force-free start: F = 0 and the unloaded torsion equilibrium (PCS, tau_L = 0).
  void start(PcsTracker& tracker, const Actuation& q, long sample) override;

  /// One sample (dt >= 0 since the previous); returns the model state at the new estimate.
  /// The paper's observer measures positions only (readings.axes are not used).
  PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                  const SensorReadings& readings) override;

  /// ||Omega_F|| of eq. 12 at a state (diffusion proportional to the distal torsions).
  double force_diffusion(const PcsState& st) const override {
    return opt_.omega_F_or_start() * (J_tauF_.transpose() * st.tau_L).cwiseAbs().norm();
  }

 private:
  Eigen::Matrix3Xd forces_of(const Eigen::VectorXd& z) const {
    return Eigen::Map<const Eigen::Matrix3Xd>(z.data(), 3, nf_) * opt_.force_scale;
  }

  bool needs_switch(long sample, const Actuation& q) const;

  /// Clip the step to the trust radius, evaluate the model there, and (adaptive) compare the
  /// achieved reduction of the innovation with the linear prediction; shorter retries when the
  /// model has no equilibrium or the innovation grows.
  PcsState trust_region_step(PcsTracker& tracker, const SampleId& where, const Actuation& q,
                             const Eigen::Matrix3Xd& measured, const Eigen::VectorXd& nu, const Eigen::VectorXd& step);

  /// Scaled innovation: [-tau_L / torsion_scale; (y - Y) / position_noise; prior rows
  /// -eps_R F; damping rows 0 (eps_D (F - F_hat) at F_hat)], in the row order of mode_.C.
  Eigen::VectorXd innovation(const Eigen::Matrix3Xd& measured, const Eigen::VectorXd& tau_L, const Eigen::VectorXd& Y,
                             const Eigen::VectorXd& z) const;

  void linearise(PcsTracker& tracker, const Actuation& q, long sample, int index);

  ObserverOptions opt_;
  int nf_ = 0, n_ = 0, ns_ = 0;
  Eigen::VectorXd z_;                                                  // scaled state [F / force_scale; tau0]
  double radius_ = 0.0;                                                // adaptive trust radius (N)
  double innovation_scale_ = std::numeric_limits<double>::infinity();  // |nu_positions|_inf, last sample
  Eigen::MatrixXd J_tauF_, J_tautau_, J_tauq_, J_Pq_;
  Eigen::VectorXd last_tau_L_, last_Y_;  // nonlinear output at (z_, last_q_)
  bool have_output_ = false;
  ObserverMode mode_;
  Actuation last_q_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_KPCS_OBSERVER)
CTRFORCE_INLINE void KpcsObserver::start(PcsTracker& tracker, const Actuation& q, long sample) {
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(n_);
  tracker.model().solve(q, Eigen::Matrix3Xd::Zero(3, nf_), tau0, false);
  z_ = Eigen::VectorXd::Zero(3 * nf_ + n_);
  z_.tail(n_) = tau0;
  radius_ = opt_.max_force_step;
  innovation_scale_ = std::numeric_limits<double>::infinity();  // unknown: full damping
  have_output_ = false;
  linearise(tracker, q, sample, 0);
}

CTRFORCE_INLINE PcsState KpcsObserver::update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                                              const SensorReadings& readings) {
  const Eigen::Matrix3Xd& measured = readings.positions;
  const Eigen::VectorXd dq = have_output_ ? Eigen::VectorXd(q.q() - last_q_.q()) : Eigen::VectorXd();
  const long sample = where.sample;
  if (needs_switch(sample, q)) linearise(tracker, q, sample, mode_.index + 1);
  // Model output h(x, q) at the current estimate for the new q. Right after the previous
  // sample it is that sample's (nonlinear) output plus the first-order step in q, with the
  // mode's J_tauq and J_Pq (error O(dq^2); the paper's eq. 18 uses the linear C x). After a
  // mode switch, or on the first sample, the nonlinear model is evaluated.
  Eigen::VectorXd tau_L(n_), Y(3 * ns_);
  if (dq.size()) tracker.predict(dq, {}, {});
  if (have_output_ && mode_.first_sample != sample) {
    tau_L = last_tau_L_ + J_tauq_ * dq;
    Y = last_Y_ + J_Pq_ * dq;
  } else {
    const PcsState st = tracker.evaluate(q, forces_of(z_), z_.tail(n_), where);
    tau_L = st.tau_L;
    Y = Eigen::Map<const Eigen::VectorXd>(st.sensor_points.data(), 3 * ns_);
  }
  const Eigen::VectorXd nu = innovation(measured, tau_L, Y, z_);  // scaled y - h(x)
  innovation_scale_ = nu.segment(n_, 3 * ns_).lpNorm<Eigen::Infinity>();
  Eigen::VectorXd f = Eigen::VectorXd::Zero(z_.size());  // eq. 14, scaled: dtau0 = -gamma J^T Pi tau_L
  f.tail(n_) = -opt_.gamma * opt_.pi * (J_tautau_.transpose() * tau_L);
  Eigen::VectorXd step = Eigen::VectorXd::Zero(z_.size());
  if (dt > 0.0) {
    if (std::abs(dt - mode_.dt_M) > 1e-9 * std::max(1.0, dt)) {
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(z_.size(), z_.size());
      mode_.M = (I - dt * (mode_.A - mode_.L * mode_.C)).partialPivLu().solve(dt * I);
      mode_.dt_M = dt;
    }
    step = mode_.M * (f + mode_.L * nu);
  }
  const PcsState after = trust_region_step(tracker, where, q, measured, nu, step);
  last_tau_L_ = after.tau_L;
  last_Y_ = Eigen::Map<const Eigen::VectorXd>(after.sensor_points.data(), 3 * ns_);
  have_output_ = true;
  last_q_ = q;
  return after;
}

CTRFORCE_INLINE bool KpcsObserver::needs_switch(long sample, const Actuation& q) const {
  if (sample - mode_.first_sample >= opt_.dwell_samples) return true;
  if (opt_.switching != Switching::State) return false;
  const Eigen::VectorXd dq = q.q() - mode_.q_lin;
  return (z_ - mode_.z_lin).head(3 * nf_).lpNorm<Eigen::Infinity>() * opt_.force_scale > opt_.state_switch_force ||
         dq.head(n_).lpNorm<Eigen::Infinity>() > opt_.state_switch_rotation ||
         dq.tail(n_).lpNorm<Eigen::Infinity>() > opt_.state_switch_insertion;
}

CTRFORCE_INLINE PcsState KpcsObserver::trust_region_step(PcsTracker& tracker, const SampleId& where, const Actuation& q,
                                                         const Eigen::Matrix3Xd& measured, const Eigen::VectorXd& nu,
                                                         const Eigen::VectorXd& step) {
  const double full = step.head(3 * nf_).lpNorm<Eigen::Infinity>() * opt_.force_scale;
  const double floor = opt_.max_force_step * kMinRadiusFraction;
  double radius = opt_.adaptive_force_step ? radius_ : opt_.max_force_step;
  PcsState after;
  Eigen::VectorXd dz;
  const Eigen::Matrix3Xd P_before = tracker.force_point_guess();
  for (int tries = 0;; ++tries) {
    dz = full > radius ? Eigen::VectorXd(step * (radius / full)) : step;
    bool ok = true;
    try {
      tracker.set_force_point_guess(P_before);
      tracker.predict({}, dz.head(3 * nf_) * opt_.force_scale, dz.tail(n_));
      after = tracker.evaluate(q, forces_of(z_ + dz), (z_ + dz).tail(n_), where);
    } catch (const ConvergenceError&) {
      if (tries == kMaxTries || dz.isZero(0.0)) throw;
      ok = false;
    }
    if (ok && !opt_.adaptive_force_step) break;
    if (ok) {
      const Eigen::Index rows = kpcs_real_rows(mode_, opt_, nf_);
      const Eigen::VectorXd nu_after = innovation(
          measured, after.tau_L, Eigen::Map<const Eigen::VectorXd>(after.sensor_points.data(), 3 * ns_), z_ + dz);
      const double before = nu.head(rows).squaredNorm();
      const double predicted = before - (nu - mode_.C * dz).head(rows).squaredNorm();
      const double achieved = before - nu_after.head(rows).squaredNorm();
      const double rho = predicted > 0.0 ? achieved / predicted : 1.0;
      if (rho >= 0.0 || tries == kMaxTries || dz.isZero(0.0)) {
        if (rho > 0.75 && full > radius)
          radius = std::min(2.0 * radius, opt_.max_force_step);
        else if (rho < 0.25)
          radius = std::max(0.5 * radius, floor);
        break;
      }
    }
    radius = std::max(0.25 * std::min(radius, full), floor);        // worse or no equilibrium: shorter
    if (radius <= floor && tries >= kHoldAfterTries) radius = 0.0;  // last resort: hold the estimate
  }
  radius_ = std::max(radius, floor);
  z_ += dz;
  return after;
}

CTRFORCE_INLINE Eigen::VectorXd KpcsObserver::innovation(const Eigen::Matrix3Xd& measured, const Eigen::VectorXd& tau_L,
                                                         const Eigen::VectorXd& Y, const Eigen::VectorXd& z) const {
  Eigen::VectorXd nu = Eigen::VectorXd::Zero(mode_.C.rows());
  nu.head(n_) = -tau_L / opt_.torsion_scale;
  nu.segment(n_, 3 * ns_) =
      (Eigen::Map<const Eigen::VectorXd>(measured.data(), 3 * ns_) - Y) / opt_.position_noise_or_start();
  if (opt_.force_regularization > 0) nu.segment(n_ + 3 * ns_, 3 * nf_) = -opt_.force_regularization * z.head(3 * nf_);
  return nu;
}

CTRFORCE_INLINE void KpcsObserver::linearise(PcsTracker& tracker, const Actuation& q, long sample, int index) {
  const PcsJacobians J = tracker.model().jacobians(q, forces_of(z_), z_.tail(n_), true, /*central=*/false);
  J_tauF_ = J.J_tauF;
  J_tautau_ = J.J_tautau;
  J_tauq_ = J.J_tauq;
  J_Pq_ = J.J_Pq;
  tracker.set_linearisation(J);
  mode_ = design_kpcs_mode(opt_, J, z_, q.q(), sample, index, innovation_scale_);
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_KPCS_OBSERVER

}  // namespace ctrforce
