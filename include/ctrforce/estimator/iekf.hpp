// ctrforce — the iterated extended Kalman estimator on the KPCS model: the paper's Wiener
// forces (eq. 11-12, dF = omega_F dW) as the process model, optionally with force-rate states
// (constant velocity), the sensor positions (noise position_noise) and coil axes where the log
// has orientations (noise orientation_noise; estimator/measurement.hpp) as measurements, and
// per sample Gauss-Newton on the MAP cost (estimator/map_solve.hpp)
//   |x - x_prior|^2_{P_prior^-1} + |r(F, tau0(F))|^2,  r = (y - h) / sigma (whitened)
// to convergence. The proximal torsions are not a state: every iterate solves tau_L = 0
// (Newton on tau0 folded into the same step by eliminating d tau0 with the analytic PCS
// tangents, pcs/tangent.hpp). Steps that find no equilibrium or raise the cost are shortened.
// The posterior covariance is the inverse of the information matrix at the final iterate.
// Its parts: the force prior (force_prior.hpp), located loads' contact prior (contact_prior.hpp), the innovation gate
// (innovation_gate.hpp), the learned noise (noise_learner.hpp), the model-error allowance (model_error.hpp), the first
// sample's continuation (iekf_start_up.hpp), the PCS model's use (iekf_model.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/contact_prior.hpp"
#include "ctrforce/estimator/force_locations.hpp"
#include "ctrforce/estimator/force_prior.hpp"
#include "ctrforce/estimator/force_process.hpp"
#include "ctrforce/estimator/iekf_model.hpp"
#include "ctrforce/estimator/iekf_start_up.hpp"
#include "ctrforce/estimator/innovation_gate.hpp"
#include "ctrforce/estimator/map_solve.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/model_error.hpp"
#include "ctrforce/estimator/noise_learner.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/position_evidence.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/solver/damped_step.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

class IteratedKalman final : public EstimationMethod {
 public:
  /// Samples a set of tangents is reused for at most (the step check refreshes it sooner).
  static constexpr long kMaxTangentAge = 20;
  /// The spread of the estimate at the sensors (the learned noise's evidence, a cubic product)
  /// is recomputed with new tangents or after this many samples; between, P+ moves little.
  static constexpr long kSpreadAge = kMaxTangentAge;
  /// The model error's allowance (a PCS evaluation per uncertain parameter, about ten samples'
  /// cost) is recomputed after this many samples (1 s at 100 Hz), at a jump of the forces (the
  /// gate fired) and where the learned noise moved (ModelErrorCache::stale).
  static constexpr long kModelErrorAge = 100;

  IteratedKalman(const ObserverOptions& options, int forces, int tubes, int sensors)
      : opt_(options),
        nf_(forces),
        n_(tubes),
        ns_(sensors),
        rates_(options.force_rate_noise > 0.0),
        model_(options, forces, tubes),
        noise_(options, sensors) {}

  Eigen::Matrix3Xd forces() const override { return Eigen::Map<const Eigen::Matrix3Xd>(s_.x.data(), 3, nf_); }
  Eigen::VectorXd tau0() const override { return s_.tau0; }
  Eigen::VectorXd locations() const override {  // a patch: its centroid and extent
    return Eigen::VectorXd(s_.x.segment(3 * nf_, model_.load_states() - 3 * nf_));
  }
  double force_diffusion(const PcsState&) const override { return noise_.omega_F(); }
  const ForceUncertainty* uncertainty() const override { return &s_.u; }

  void start(PcsTracker& tracker, const Actuation& q, long) override;

  PcsState predict(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q) override;

  PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                  const SensorReadings& measured) override;

 private:
  using Linear = ReducedLinearisation;

  /// One update: the MAP cost at this sample from the prior, iterated from (x_start, tau_start)
  /// (default: the prior mean and the last torsions).
  PcsState update_from(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                       const SensorReadings& measured, const Eigen::VectorXd* x_start,
                       const Eigen::VectorXd* tau_start);

  /// What the posterior tells the noise learner (evidence_) and the model-error allowance.
  void after_update(PcsTracker& tracker, const SampleId& where, const Actuation& q, const WhitenedResidual& residual,
                    const Linear& lin, const MapIterate& it, const Eigen::VectorXd& x_prior,
                    const Eigen::MatrixXd& ridge, double gate, bool regular, const SensorReadings& measured);

  int state_size() const { return model_.load_states() + (rates_ ? 3 * nf_ : 0); }

  /// The prediction: the forces' random walk, and the located forces' arc lengths'.
  void propagate(double dt, const Actuation& q) {
    propagate_forces(s_.x, s_.P, 3 * nf_, noise_.omega_F(), rates_ ? opt_.force_rate_noise : 0.0, dt);
    locations_.propagate(s_.P, dt, q);
    model_.bound(s_.x, q);
  }

  /// The reported force covariance: the filter's plus the model error's (kept for
  /// kModelErrorAge samples).
  Eigen::MatrixXd reported_covariance() const { return model_cache_.added_to(s_.P, model_.load_states()); }

  ObserverOptions opt_;
  int nf_ = 0, n_ = 0, ns_ = 0;
  bool rates_ = false;
  IekfState s_;
  // Workspaces of update_from, kept so that their storage is reused from sample to sample.
  Eigen::MatrixXd P_before_, P_inv_, A_;
  solver::SpdFactor prior_, info_;
  solver::DampedStep damped_;  // the trust region's step (MapSolve)
  bool started_ = false;       // the first update (IekfStartUp) is done
  bool anchored_ = false;      // an update succeeded: the prior has entered in full
  ForcePrior force_prior_;
  IekfModel model_;
  ModelError model_error_;    // the error bars' allowance for model error (model_uncertainty)
  ForceLocations locations_;  // located forces: their arc lengths' prior, walk and evidence
  ModelErrorCache model_cache_;
  NoiseLearner noise_;
  NoiseEvidence evidence_;
  PositionEvidence positions_;  // the learned tracker noise's evidence
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF)
CTRFORCE_INLINE void IteratedKalman::start(PcsTracker& tracker, const Actuation& q, long) {
  const int m = state_size();
  s_.x = Eigen::VectorXd::Zero(m);
  s_.tau0 = Eigen::VectorXd::Zero(n_);
  tracker.model().solve(q, Eigen::Matrix3Xd::Zero(3, tracker.model().force_count()), s_.tau0, false);
  s_.P = Eigen::MatrixXd::Identity(m, m) * (opt_.initial_force_std * opt_.initial_force_std);
  locations_ = ForceLocations(opt_, nf_);
  locations_.start(s_.x, s_.P, tracker.model().force_fractions(), q);
  s_.u.weakest_direction = Eigen::VectorXd::Unit(model_.load_states(), 0);
  s_.last = Linear{};
  s_.points.clear();
  started_ = false;
  anchored_ = false;
  force_prior_.reset();
  model_cache_ = ModelErrorCache{};
  model_error_ = ModelError(tracker.model(), opt_.model_uncertainty);
  noise_.reset();
  positions_.reset();
  s_.u.position_noise = noise_.position_noise();
}

CTRFORCE_INLINE PcsState IteratedKalman::predict(PcsTracker& tracker, const SampleId& where, double dt,
                                                 const Actuation& q) {
  s_.u.omega_F = noise_.omega_F();
  propagate(dt, q);
  s_.u.covariance = reported_covariance();
  locations_.report(s_.u.covariance, s_.last, q, s_.x);
  s_.u.linearisations = 0;
  s_.u.evaluations = 1;
  return model_.evaluate(tracker, where, q, s_.x, s_.tau0);
}

CTRFORCE_INLINE PcsState IteratedKalman::update(PcsTracker& tracker, const SampleId& where, double dt,
                                                const Actuation& q, const SensorReadings& measured) {
  const bool first = !started_;
  started_ = true;
  evidence_ = NoiseEvidence{};
  // The first sample teaches nothing about the noise: its prior is the wide initial one.
  PcsState st;
  if (first) {
    const IekfStartUp::Update step = [&](const SensorReadings& y, const Eigen::VectorXd* x, const Eigen::VectorXd* t) {
      return update_from(tracker, where, dt, q, y, x, t);
    };
    const IekfStartUp::Evaluate at = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& t) {
      return model_.evaluate(tracker, where, q, x, t);
    };
    const Eigen::VectorXd x0 = s_.x;
    const Eigen::MatrixXd P0 = s_.P;
    st = IekfStartUp::run(s_, measured, step, at);
    anchored_ = true;
    st = IekfStartUp::resolve_first(s_, measured, x0, P0, st, step);
  } else {
    st = update_from(tracker, where, dt, q, measured, nullptr, nullptr);
  }
  anchored_ = true;
  if (!first) noise_.observe(evidence_, dt);
  return st;
}

CTRFORCE_INLINE PcsState IteratedKalman::update_from(PcsTracker& tracker, const SampleId& where, double dt,
                                                     const Actuation& q, const SensorReadings& measured,
                                                     const Eigen::VectorXd* x_start, const Eigen::VectorXd* tau_start) {
  const Eigen::VectorXd x_before = s_.x;
  P_before_ = s_.P;  // storage kept between samples (150 x 150 with many points)
  s_.u.omega_F = noise_.omega_F();
  propagate(dt, q);
  const Eigen::VectorXd x_prior = s_.x;
  const WhitenedResidual learned(measured, noise_.position_noise(), opt_.orientation_noise);
  const bool reuse = s_.last.reusable(where.sample, learned, kMaxTangentAge);
  const WhitenedResidual residual(
      measured, reuse ? Eigen::VectorXd(s_.last.row_noise(Eigen::seqN(0, ns_, 3))) : noise_.position_noise(),
      opt_.orientation_noise);
  s_.u.position_noise = residual.position_noise();

  MapIterate it{x_start ? *x_start : x_prior, tau_start ? *tau_start : s_.tau0, {}, 0.0};
  // Warm start for the new actuation: the force points continue their last motion (the
  // tangents have no derivative in beta; a smooth path makes this second order).
  const std::vector<Eigen::Matrix3Xd>& points = s_.points;
  if (points.size() == 2 && points[1].cols() == tracker.model().point_count())
    tracker.set_force_point_guess(2 * points[1] - points[0]);
  try {
    it.st = model_.evaluate(tracker, where, q, it.x, it.tau);
  } catch (const ConvergenceError&) {  // no equilibrium at the prior: hold the last estimate
    s_.x = x_before;
    s_.P = P_before_;
    throw;
  }
  s_.u.linearisations = 0;
  s_.u.evaluations = 1;
  positions_.prior(it.st);
  model_.refresh_chord(tracker, q, it.x, it.tau, it.st);
  // The forces and q move little per sample: the last sample's tangents predict this one's
  // step, and the step's check re-linearises when they no longer do.
  if (!reuse) {
    s_.last = model_.linearise(tracker, q, it.x, it.tau, it.st, residual, s_.u.linearisations);
    s_.last.sample = s_.last.whitened = where.sample;
  } else {
    s_.last.refresh(it.st, residual);
  }
  Linear& lin = s_.last;  // kept for the next sample
  if (!prior_.compute(s_.P)) throw ConvergenceError(where.describe() + ": prior covariance lost definiteness", 0, 0);
  prior_.take_inverse(P_inv_);
  const int f = model_.load_states();
  // The information matrix A = P^-1 + H^T H (+ the force and contact priors' rows) of the current
  // linearisation and prior; the priors are held for this sample's iterations.
  Eigen::MatrixXd ridge = force_prior_.weight(opt_.force_prior_std, noise_.omega_F(), dt, anchored_, lin, 3 * nf_);
  const MapSolve map(opt_, model_, tracker, where, q, residual, x_prior, P_inv_, ridge);
  map.information(lin, A_, info_);
  const InnovationGate gate = InnovationGate::at(lin, P_inv_, ridge, info_, opt_.innovation_gate);
  s_.u.normalized_innovation = gate.nis;
  if (gate.scale != 1.0) {
    s_.P *= gate.scale;
    P_inv_ /= gate.scale;
  } else if (model_.locates()) {  // the contact prior, built at the prior's place and force: not at a jump
    ContactPrior::add_to(ridge, opt_.contact_friction, model_.load_tangents(it.st), model_.load_places(q, x_prior),
                         x_prior, s_.P, lin.HtH);
  }
  if (gate.scale != 1.0 || model_.locates()) map.information(lin, A_, info_);
  const bool regular = x_start == nullptr;  // the sample's own update, not a start-up target
  if (regular && noise_.learns_positions() && noise_.uses_innovations()) {
    const Eigen::VectorXd& sigma = residual.position_noise();
    evidence_.squared = NoiseEvidence::per_sensor_squares(residual.at(it.st), sigma) -
                        sigma.cwiseAbs2().cwiseProduct(NoiseEvidence::spread(lin, ns_, s_.P.topLeftCorner(f, f)));
    evidence_.coordinates = Eigen::VectorXd::Constant(ns_, 3.0);
  }
  it.cost = map.cost(it.x, residual.at(it.st), it.st);
  map.iterate(it, lin, true, A_, info_, damped_, s_.u);
  if (s_.points.size() == 2) s_.points.erase(s_.points.begin());
  s_.points.push_back(it.st.force_points);
  info_.take_inverse(s_.P);  // the posterior at the final linearisation, exactly symmetric
  after_update(tracker, where, q, residual, lin, it, x_prior, ridge, gate.scale, regular, measured);
  s_.x = it.x;
  s_.tau0 = it.tau;
  s_.u.covariance = reported_covariance();
  locations_.report(s_.u.covariance, lin, q, s_.x);
  lin.identify(s_.u.weakest_direction);
  s_.u.weakest_singular_value = lin.weakest_singular_value;
  s_.u.weakest_direction = lin.weakest_direction;
  s_.cost = it.cost;
  return it.st;
}

CTRFORCE_INLINE void IteratedKalman::after_update(PcsTracker& tracker, const SampleId& where, const Actuation& q,
                                                  const WhitenedResidual& residual, const Linear& lin,
                                                  const MapIterate& it, const Eigen::VectorXd& x_prior,
                                                  const Eigen::MatrixXd& ridge, double gate, bool regular,
                                                  const SensorReadings& measured) {
  const int f = model_.load_states();
  if (regular)
    positions_.collect(noise_, lin, residual, it.st, measured, s_.P.topLeftCorner(f, f), gate != 1.0, where.sample,
                       kSpreadAge, ns_, evidence_);
  evidence_.positions = regular && evidence_.squared.size() == ns_;
  // The walk seen through the sensors: the directions they barely see (equivalent force sets)
  // wander with model error, and counted like the others they drove the learned intensity up.
  evidence_.process = NoiseEvidence::walk_seen(lin, it.x - x_prior, s_.P, P_before_, 3 * nf_);
  evidence_.walk = regular && gate == 1.0 && !rates_ && std::isfinite(evidence_.process) &&
                   where.sample >= NoiseLearner::kWalkSettle;
  ModelErrorCache& mc = model_cache_;
  if (regular && model_error_.active() &&
      mc.stale(where.sample, kModelErrorAge, residual.position_noise(), gate != 1.0, f)) {
    mc.sample = where.sample;
    mc.noise = residual.position_noise();
    try {
      const Eigen::Matrix3Xd F = model_.point_forces(it.x);
      const std::vector<double> at = model_.locates() ? model_.fractions(q, it.x) : std::vector<double>();
      mc.covariance = model_error_.covariance(
          model_error_.sensitivity(q, F, it.tau, it.st, residual, lin, ridge, tracker.chord(),
                                   model_.fixed_point_tolerance(tracker), model_.locates() ? &at : nullptr));
    } catch (const ConvergenceError&) {  // keep the last allowance until the next
    }
  }
}

#endif  // CTRFORCE_DEFINE_ESTIMATOR_IEKF

}  // namespace ctrforce
