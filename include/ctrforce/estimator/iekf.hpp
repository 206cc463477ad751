// ctrforce — the iterated extended Kalman estimator on the KPCS model: the paper's Wiener
// forces (eq. 11-12, dF = omega_F dW) as the process model, optionally with force-rate states
// (constant velocity), the sensor positions (noise position_noise) and coil axes where the log
// has orientations (noise orientation_noise; estimator/measurement.hpp) as measurements, and
// per sample Gauss-Newton on the MAP cost
//   |x - x_prior|^2_{P_prior^-1} + |r(F, tau0(F))|^2,  r = (y - h) / sigma (whitened)
// to convergence. The proximal torsions are not a state: every iterate solves tau_L = 0
// (Newton on tau0 folded into the same step by eliminating d tau0 with the analytic PCS
// tangents, pcs/tangent.hpp). Steps that find no equilibrium or raise the cost are shortened.
// The posterior covariance is the inverse of the information matrix at the final iterate.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/model_error.hpp"
#include "ctrforce/estimator/noise_learner.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/solver/damped_step.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

class IteratedKalman final : public EstimationMethod {
 public:
  /// Step shortenings (x 1/4 each) before an iteration gives up and keeps its iterate.
  static constexpr int kMaxShortenings = 6;
  /// Largest factor the innovation gate scales the prior covariance by.
  static constexpr double kMaxPriorScale = 1e6;
  /// Fixed-point sweeps above which the chord is refreshed (a good chord takes two; the Newton
  /// fallback counts at least five).
  static constexpr int kChordIterations = 2;
  /// Fixed-point tolerance as a fraction of position_noise, or where it is learned of its 1 mm
  /// start (a learned noise falls toward its floor on a noise-free log, and the sweeps with it
  /// would triple the cost of a sample; 0.1 um is far below any tracker).
  static constexpr double kFixedPointFraction = 1e-4;
  /// Cost increase still accepted (the cost is chi-square-like, O(measurements); this is far
  /// below its spread and above the fixed point's rounding at kFixedPointFraction).
  static constexpr double kCostSlack = 1e-3;
  /// Samples a set of tangents is reused for at most (the step check refreshes it sooner).
  static constexpr long kMaxTangentAge = 20;
  /// Fixed-point sweeps a trial step may take: one without a quick equilibrium is shortened
  /// (the start of a log takes wild first steps under the wide initial prior).
  static constexpr int kTrialSweeps = 40;
  /// Start-up continuation (start_up): the largest move of the targets per step (m) and the
  /// most steps.
  static constexpr double kStartUpStride = 0.005;
  static constexpr int kMaxStartUpSteps = 16;
  /// force_prior: the full prior fades out where a sample's information times s^2 passes
  /// this (the weak directions of three point forces for a distributed load: 1e-6; the seen
  /// directions of a hung weight in the experiment analogue: 2-5, where it is 1e-7 of full).
  static constexpr double kSeenScale = 0.1;
  /// The spread of the estimate at the sensors (the learned noise's evidence, a cubic product)
  /// is recomputed with new tangents or after this many samples; between, P+ moves little.
  static constexpr long kSpreadAge = kMaxTangentAge;
  /// The model error's allowance (a PCS evaluation per uncertain parameter, together about ten
  /// samples' cost) is recomputed after this many samples, or at once when the innovation gate
  /// fired (a jump of the forces): it moves with the configuration and the forces, slowly
  /// between (1 s at 100 Hz).
  static constexpr long kModelErrorAge = 100;

  IteratedKalman(const ObserverOptions& options, int forces, int tubes, int sensors)
      : opt_(options),
        nf_(forces),
        n_(tubes),
        ns_(sensors),
        rates_(options.force_rate_noise > 0.0),
        noise_(options, sensors) {}

  Eigen::Matrix3Xd forces() const override { return Eigen::Map<const Eigen::Matrix3Xd>(x_.data(), 3, nf_); }
  Eigen::VectorXd tau0() const override { return tau0_; }
  double force_diffusion(const PcsState&) const override { return noise_.omega_F(); }
  const ForceUncertainty* uncertainty() const override { return &u_; }

  void start(PcsTracker& tracker, const Actuation& q, long) override;

  PcsState predict(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q) override;

  PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                  const SensorReadings& measured) override;

 private:
  /// The first update: the log can start far from the force-free model (the robot already
  /// in contact: tens of mm). One Gauss-Newton solve from F = 0 then follows the linearisation
  /// wherever it points, often to a large axial force on another equilibrium branch that
  /// explains a lateral deflection of a single tip point, and stays there. Continuation on the
  /// data instead: the MAP problem is solved for targets moving from the force-free sensor
  /// positions to the measured ones in steps of at most kStartUpStride, each from the last
  /// one's solution, so the estimate stays on the branch connected to the unloaded robot, as
  /// the loads were applied. Only the final solve, on the real measurement, updates the
  /// covariance: the intermediate targets carry no information. The direct solve from F = 0
  /// runs too, and the lower MAP cost wins (with model error the connected branch need not
  /// be the one the data favour).
  PcsState start_up(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                    const SensorReadings& measured);

  /// The first sample once more, from the prior start() left (x0, P0) but iterated from where
  /// start_up's full force prior found the forces, under the faded prior of every later sample:
  /// the full one shrinks a force the sensors see (a 0.2 N weight by a third at the 1 mm start
  /// noise) and claims the shrunk value to a few mN, which the following samples then undo
  /// only slowly. Keeps start_up's result `found` where the re-solve fails.
  PcsState resolve_first(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                         const SensorReadings& measured, const Eigen::VectorXd& x0, const Eigen::MatrixXd& P0,
                         const PcsState& found);

  /// One update: the MAP cost at this sample from the prior, iterated from (x_start, tau_start)
  /// (default: the prior mean and the last torsions).
  PcsState update_from(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                       const SensorReadings& measured, const Eigen::VectorXd* x_start,
                       const Eigen::VectorXd* tau_start);

  using Linear = ReducedLinearisation;

  /// A fresh fixed-point chord when the last evaluation needed many iterations.
  static void refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                            const Eigen::VectorXd& tau, const PcsState& st);

  int state_size() const { return (rates_ ? 6 : 3) * nf_; }

  /// This sample's F = 0 prior (force_prior_std = s) as an information matrix on the forces,
  /// per direction of the force space given this sample's information HtH (eigenvalues lambda):
  /// - where the sensors barely see (lambda s^2 << 1: equivalent force sets, the axial force
  ///   of a tip sensor) the full 1/s^2, so that model error cannot drive the forces there;
  /// - where they see, the weight fades ((1 + (lambda s^2 / kSeenScale)^2)^-2) to the one that holds the
  ///   stationary prior N(0, s^2) of the random walk (q = omega_F^2 dt): q / (s^2 (s^2 + q)),
  ///   from 1/s^2 = 1/(s^2 + q) + w with no data. The full weight at every sample would
  ///   shrink each force by w / (w + lambda) (17-34 % in the experiment analogue) and its
  ///   error bars with it.
  /// Until an update succeeds, the full prior in every direction: the first sample has nothing
  /// else to hold it, and a start from a wrong combination of forces would persist.
  /// The part from HtH is kept while the tangents are (it costs a factorisation of an f x f matrix).
  Eigen::MatrixXd force_prior(double dt, const Linear& lin);

  /// Whether this sample starts from the last sample's tangents (which then also fix the
  /// tracker noise it weighs by: a learned noise enters with the next tangents, at most
  /// kMaxTangentAge samples later, so that H, H^T H and what is kept with them stay valid).
  bool reuses_tangents(const SampleId& where, const WhitenedResidual& learned) const {
    return last_.sample >= 0 && where.sample - last_.sample < kMaxTangentAge &&
           where.sample - last_.whitened < kMaxTangentAge && last_.axis_sensors == learned.axis_sensors() &&
           last_.row_noise.size() == learned.size();
  }

  /// What the last update_from saw of the noise levels (NoiseLearner's evidence); update()
  /// hands it on once the sample's estimate is final.
  struct NoiseEvidence {
    Eigen::VectorXd squared, coordinates;  // per sensor, NoiseLearner::observe_positions
    double process = 0.0;                  // (|H dF|^2 + <H^T H, P+ - P+_before>) / tr H^T H, N^2
    bool positions = false, walk = false;
  };
  /// Per sensor, sigma_k^2 |r_k|^2 (m^2) of the whitened position rows of r.
  static Eigen::VectorXd per_sensor_squares(const Eigen::VectorXd& r, const Eigen::VectorXd& sigma) {
    Eigen::VectorXd out(sigma.size());
    for (Eigen::Index k = 0; k < sigma.size(); ++k) out(k) = sigma(k) * sigma(k) * r.segment<3>(3 * k).squaredNorm();
    return out;
  }
  /// Per sensor, tr(H~_k P H~_k^T) (whitened) for the force covariance block P (3 NF).
  static Eigen::VectorXd spread(const Linear& lin, int sensors, const Eigen::MatrixXd& P);

  void propagate(double dt);

  /// The reported force covariance: the filter's plus the model error's (kept for
  /// kModelErrorAge samples).
  Eigen::MatrixXd reported_covariance() const {
    const int f = 3 * nf_;
    Eigen::MatrixXd out = P_.topLeftCorner(f, f);
    if (model_cache_.covariance.rows() == f) out += model_cache_.covariance;
    return out;
  }

  /// The fixed point's tolerance (m): far below the tracker noise, not at machine precision
  /// (sweeps are the cost).
  double fixed_point_tolerance(const PcsTracker& tracker) const {
    return std::max(tracker.model().options().fixed_point_tolerance,
                    kFixedPointFraction * opt_.position_noise_or_start());
  }

  PcsState evaluate(PcsTracker& tracker, const SampleId& where, const Actuation& q, const Eigen::VectorXd& x,
                    const Eigen::VectorXd& tau, int max_sweeps = -1) const;

  Linear linearise(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x, const Eigen::VectorXd& tau,
                   const PcsState& st, const WhitenedResidual& residual);

  /// Normalised innovation squared per measurement at the prior, nu^T S^-1 nu / m with
  /// S = H P H^T + I (whitened), by Woodbury from the information matrix `info` (the forces'
  /// marginal posterior depends only on their marginal prior, so the rate states drop out):
  ///   nu^T S^-1 nu = |nu|^2 - b^T A^-1 b,  b = [H^T nu; 0].
  /// Above innovation_gate the random-walk prior is too confident for what happened (a contact
  /// onset or release): returns the factor on the prior covariance that makes the innovation
  /// plausible (NIS = 1; else 1), so the update follows the jump at once instead of a Kalman lag.
  double innovation_statistics(const Linear& lin, const Eigen::MatrixXd& P_inv, const Eigen::MatrixXd& ridge,
                               const solver::SpdFactor& info);

  ObserverOptions opt_;
  int nf_ = 0, n_ = 0, ns_ = 0;
  bool rates_ = false;
  Eigen::VectorXd x_, tau0_;  // x = [F (3 NF); dF/dt (3 NF, with rates)]
  Eigen::MatrixXd P_;
  // Workspaces of update_from, kept so that their storage is reused from sample to sample.
  Eigen::MatrixXd P_before_, P_inv_, A_;
  solver::SpdFactor prior_, info_;
  solver::DampedStep damped_;  // the trust region's step (update_from)
  ForceUncertainty u_;
  Linear last_;                           // tangents of the last linearisation, reused while they predict well
  std::vector<Eigen::Matrix3Xd> points_;  // converged force points of the last two samples
  bool started_ = false;                  // the first update (start_up) is done
  bool anchored_ = false;                 // an update succeeded: the prior has entered in full
  double last_cost_ = 0.0;                // MAP cost at the last update's final iterate
  struct PriorCache {                     // force_prior's part from HtH and the tangents it was made from
    Eigen::MatrixXd weight;
    long tangents = -1;
    bool anchored = false;
  } prior_cache_;
  struct SpreadCache {  // spread() at the sensors, the tangents and sample it was made at
    Eigen::VectorXd t;
    long tangents = -1, sample = -1;
  } spread_cache_;
  long tangents_made_ = 0;  // linearisations so far: their ids
  ModelError model_error_;  // the error bars' allowance for model error (model_uncertainty)
  struct ModelErrorCache {  // its covariance and the sample it was made at
    Eigen::MatrixXd covariance;
    long sample = -1;
  } model_cache_;
  NoiseLearner noise_;
  NoiseEvidence evidence_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF)
CTRFORCE_INLINE void IteratedKalman::start(PcsTracker& tracker, const Actuation& q, long) {
  const int m = state_size();
  x_ = Eigen::VectorXd::Zero(m);
  tau0_ = Eigen::VectorXd::Zero(n_);
  tracker.model().solve(q, Eigen::Matrix3Xd::Zero(3, nf_), tau0_, false);
  P_ = Eigen::MatrixXd::Identity(m, m) * (opt_.initial_force_std * opt_.initial_force_std);
  u_.weakest_direction = Eigen::VectorXd::Unit(3 * nf_, 0);
  last_ = Linear{};
  points_.clear();
  started_ = false;
  anchored_ = false;
  prior_cache_ = PriorCache{};
  spread_cache_ = SpreadCache{};
  model_cache_ = ModelErrorCache{};
  model_error_ = ModelError(tracker.model(), opt_.model_uncertainty);
  noise_.reset();
  u_.position_noise = noise_.position_noise();
}

CTRFORCE_INLINE PcsState IteratedKalman::predict(PcsTracker& tracker, const SampleId& where, double dt,
                                                 const Actuation& q) {
  u_.omega_F = noise_.omega_F();
  propagate(dt);
  u_.covariance = reported_covariance();
  u_.linearisations = 0;
  u_.evaluations = 1;
  return evaluate(tracker, where, q, x_, tau0_);
}

CTRFORCE_INLINE PcsState IteratedKalman::update(PcsTracker& tracker, const SampleId& where, double dt,
                                                const Actuation& q, const SensorReadings& measured) {
  const bool first = !started_;
  started_ = true;
  evidence_ = NoiseEvidence{};
  // The first sample teaches nothing about the noise: its prior is the wide initial one.
  PcsState st;
  if (first) {
    const Eigen::VectorXd x0 = x_;
    const Eigen::MatrixXd P0 = P_;
    st = start_up(tracker, where, dt, q, measured);
    anchored_ = true;
    st = resolve_first(tracker, where, dt, q, measured, x0, P0, st);
  } else {
    st = update_from(tracker, where, dt, q, measured, nullptr, nullptr);
  }
  anchored_ = true;
  if (!first && evidence_.positions) noise_.observe_positions(evidence_.squared, evidence_.coordinates);
  if (!first && evidence_.walk) noise_.observe_process(evidence_.process, 1, dt);
  return st;
}

CTRFORCE_INLINE PcsState IteratedKalman::resolve_first(PcsTracker& tracker, const SampleId& where, double dt,
                                                       const Actuation& q, const SensorReadings& measured,
                                                       const Eigen::VectorXd& x0, const Eigen::MatrixXd& P0,
                                                       const PcsState& found) {
  const Eigen::VectorXd xs = x_, ts = tau0_;
  const Eigen::MatrixXd P_found = P_;
  const ForceUncertainty u_found = u_;
  x_ = x0;
  P_ = P0;
  last_.sample = -1;  // fresh tangents at the point found: start_up's were taken on the way there
  try {
    return update_from(tracker, where, dt, q, measured, &xs, &ts);
  } catch (const ConvergenceError&) {
    x_ = xs;
    tau0_ = ts;
    P_ = P_found;
    u_ = u_found;
    return found;
  }
}

CTRFORCE_INLINE PcsState IteratedKalman::start_up(PcsTracker& tracker, const SampleId& where, double dt,
                                                  const Actuation& q, const SensorReadings& measured) {
  Eigen::Matrix3Xd h0;
  try {
    h0 = evaluate(tracker, where, q, x_, tau0_).sensor_points;
  } catch (const ConvergenceError&) {
    return update_from(tracker, where, dt, q, measured, nullptr, nullptr);
  }
  const Eigen::Matrix3Xd gap = measured.positions - h0;
  const int steps = gap.allFinite() && gap.cols() == h0.cols()
                        ? static_cast<int>(std::ceil(gap.colwise().norm().maxCoeff() / kStartUpStride))
                        : 1;
  if (steps <= 1) return update_from(tracker, where, dt, q, measured, nullptr, nullptr);
  const int k_max = std::min(steps, kMaxStartUpSteps);
  const Eigen::VectorXd x0 = x_, tau_0 = tau0_;
  const Eigen::MatrixXd P0 = P_;
  // Each candidate starts from the state start() left, the tracker's warm starts included.
  auto from_the_start = [&] {
    x_ = x0;
    P_ = P0;
    tau0_ = tau_0;
    points_.clear();
    last_ = Linear{};
    try {
      evaluate(tracker, where, q, x0, tau_0);
    } catch (const ConvergenceError&) {  // it converged for h0 above
    }
  };
  struct Outcome {
    PcsState st;
    Eigen::VectorXd x, tau;
    Eigen::MatrixXd P;
    Linear lin;
    ForceUncertainty u;
    std::vector<Eigen::Matrix3Xd> points;
    double cost = std::numeric_limits<double>::infinity();
  };
  auto keep = [&](const PcsState& st) { return Outcome{st, x_, tau0_, P_, last_, u_, points_, last_cost_}; };
  Outcome continued, direct;
  Eigen::VectorXd xs = x0, ts = tau_0;
  for (int k = 1; k < k_max; ++k) {
    SensorReadings target;  // positions only: a coil axis enters with the real measurement
    target.positions = h0 + (static_cast<double>(k) / k_max) * gap;
    try {
      update_from(tracker, where, dt, q, target, &xs, &ts);
      xs = x_;
      ts = tau0_;
    } catch (const ConvergenceError&) {
      break;  // continue from the last target reached
    }
    x_ = x0;
    P_ = P0;
    tau0_ = tau_0;
  }
  x_ = x0;
  P_ = P0;
  tau0_ = tau_0;
  points_.clear();
  try {
    continued = keep(update_from(tracker, where, dt, q, measured, &xs, &ts));
  } catch (const ConvergenceError&) {
  }
  from_the_start();
  try {
    direct = keep(update_from(tracker, where, dt, q, measured, nullptr, nullptr));
  } catch (const ConvergenceError&) {
    if (!std::isfinite(continued.cost)) throw;
  }
  if (!(continued.cost <= direct.cost)) return direct.st;  // the tracker is at it
  x_ = continued.x;
  tau0_ = continued.tau;
  P_ = continued.P;
  last_ = continued.lin;
  u_ = continued.u;
  points_ = continued.points;
  try {  // the tracker's warm starts back at the chosen point
    evaluate(tracker, where, q, x_, tau0_);
  } catch (const ConvergenceError&) {
  }
  return continued.st;
}

CTRFORCE_INLINE PcsState IteratedKalman::update_from(PcsTracker& tracker, const SampleId& where, double dt,
                                                     const Actuation& q, const SensorReadings& measured,
                                                     const Eigen::VectorXd* x_start, const Eigen::VectorXd* tau_start) {
  const Eigen::VectorXd x_before = x_;
  P_before_ = P_;  // storage kept between samples (150 x 150 with many points)
  u_.omega_F = noise_.omega_F();
  propagate(dt);
  const Eigen::VectorXd x_prior = x_;
  bool converged = false;
  const WhitenedResidual learned(measured, noise_.position_noise(), opt_.orientation_noise);
  const bool reuse = reuses_tangents(where, learned);
  const WhitenedResidual residual(
      measured, reuse ? Eigen::VectorXd(last_.row_noise(Eigen::seqN(0, ns_, 3))) : noise_.position_noise(),
      opt_.orientation_noise);
  u_.position_noise = residual.position_noise();

  Eigen::VectorXd x = x_start ? *x_start : x_prior, tau = tau_start ? *tau_start : tau0_;
  PcsState st;
  // Warm start for the new actuation: the force points continue their last motion (the
  // tangents have no derivative in beta; a smooth path makes this second order).
  if (points_.size() == 2 && points_[1].cols() == nf_) tracker.set_force_point_guess(2 * points_[1] - points_[0]);
  try {
    st = evaluate(tracker, where, q, x, tau);
  } catch (const ConvergenceError&) {  // no equilibrium at the prior: hold the last estimate
    x_ = x_before;
    P_ = P_before_;
    throw;
  }
  u_.linearisations = 0;
  u_.evaluations = 1;
  refresh_chord(tracker, q, x, tau, st);
  // The forces and q move little per sample: the last sample's tangents predict this one's
  // step, and the step's check below re-linearises when they no longer do.
  if (!reuse) {
    last_ = linearise(tracker, q, x, tau, st, residual);
    last_.sample = last_.whitened = where.sample;
  } else {
    last_.refresh(st, residual);
  }
  Linear& lin = last_;  // kept for the next sample
  if (!prior_.compute(P_)) throw ConvergenceError(where.describe() + ": prior covariance lost definiteness", 0, 0);
  Eigen::MatrixXd& P_inv = P_inv_;
  prior_.take_inverse(P_inv);
  const int f = 3 * nf_;
  // The information matrix A = P^-1 + H^T H (+ the force scale's F = 0 rows) of the current
  // linearisation and prior.
  const Eigen::MatrixXd ridge = force_prior(dt, lin);  // held for this sample's iterations
  solver::SpdFactor& info = info_;
  auto information = [&]() {
    Eigen::MatrixXd& A = A_;
    A = P_inv;
    A.topLeftCorner(f, f) += lin.HtH + ridge;
    if (!info.compute_in_place(A))
      throw ConvergenceError(where.describe() + ": information matrix lost definiteness", 0, 0);
  };
  information();
  const double gate = innovation_statistics(lin, P_inv, ridge, info);
  if (gate != 1.0) {
    P_ *= gate;
    P_inv /= gate;
    information();
  }
  const bool regular = x_start == nullptr;  // the sample's own update, not a start-up target
  if (regular && noise_.learns_positions() && noise_.uses_innovations()) {
    const Eigen::VectorXd& sigma = residual.position_noise();
    evidence_.squared = per_sensor_squares(residual.at(st), sigma) -
                        sigma.cwiseAbs2().cwiseProduct(spread(lin, ns_, P_.topLeftCorner(f, f)));
    evidence_.coordinates = Eigen::VectorXd::Constant(ns_, 3.0);
  }
  bool info_current = true;  // info belongs to lin
  auto cost = [&](const Eigen::VectorXd& xs, const Eigen::VectorXd& r, const PcsState& s) {
    const Eigen::VectorXd d = xs - x_prior;
    const double torsion = s.tau_L.squaredNorm() / (opt_.torsion_scale * opt_.torsion_scale);
    return d.dot(P_inv * d) + r.squaredNorm() + torsion + xs.head(f).dot(ridge * xs.head(f));
  };
  double J = cost(x, residual.at(st), st);
  for (int it = 0; it < opt_.iterations; ++it) {
    // IEKF step (information form): the minimum of the cost linearised at x,
    //   x+ = x_prior + A^-1 (H^T (r~ - H (x_prior - x)) - ridge F_prior).
    if (!info_current) information();
    info_current = true;
    Eigen::VectorXd b = Eigen::VectorXd::Zero(x.size());
    b.head(f).noalias() = lin.H.transpose() * (lin.r - lin.H * (x_prior - x).head(f));
    b.head(f).noalias() -= ridge * x_prior.head(f);
    Eigen::VectorXd dx = info.solve(b) + (x_prior - x);
    // Trust region: far from the data (the first samples, model error) the linearisation can
    // point at forces on another equilibrium branch; walk there in bounded steps instead,
    // damped (the weakly seen directions shortened first), not scaled (solver/damped_step.hpp).
    const double biggest = dx.head(f).lpNorm<Eigen::Infinity>();
    const bool clipped = opt_.iteration_force_step > 0 && biggest > opt_.iteration_force_step;
    if (clipped) {
      Eigen::MatrixXd A = P_inv;  // the information matrix (info holds only its factor)
      A.topLeftCorner(f, f) += lin.HtH + ridge;
      const Eigen::VectorXd g = -(A * dx);
      dx = damped_(A, g, f, opt_.iteration_force_step);
    }
    bool accepted = false;
    double lambda = 4.0;
    for (int shorten = 0; shorten <= kMaxShortenings && !accepted; ++shorten) {
      lambda *= 0.25;
      const Eigen::VectorXd xt = x + lambda * dx;
      const Eigen::VectorXd taut = tau - lambda * (lin.torsion_offset + lin.torsion_gain * dx.head(f));
      PcsState trial;
      const Eigen::Matrix3Xd guess = tracker.force_point_guess();
      ++u_.evaluations;
      try {
        tracker.predict({}, (xt - x).head(f), taut - tau);
        trial = evaluate(tracker, where, q, xt, taut, kTrialSweeps);
      } catch (const ConvergenceError&) {
        tracker.set_force_point_guess(guess);
        continue;
      }
      refresh_chord(tracker, q, xt, taut, trial);
      const Eigen::VectorXd rt = residual.at(trial);
      const double Jt = cost(xt, rt, trial);
      if (!(Jt <= J + kCostSlack)) continue;
      accepted = true;
      // How well the linear model predicted the new point: when it did, a further
      // Gauss-Newton step would be negligible (converged without another linearisation).
      const Eigen::VectorXd predicted = lin.r - lin.H * (xt - x).head(f);
      const double mismatch = std::max((rt - predicted).lpNorm<Eigen::Infinity>(),
                                       trial.tau_L.lpNorm<Eigen::Infinity>() / opt_.torsion_scale);
      x = xt;
      tau = taut;
      st = trial;
      J = Jt;
      converged = !clipped && lambda == 1.0 && mismatch < opt_.iteration_tolerance;
    }
    if (!accepted || converged) break;
    const long whitened = lin.whitened;  // by this sample's residual: the noise chosen then
    lin = linearise(tracker, q, x, tau, st, residual);
    lin.sample = where.sample;
    lin.whitened = whitened;
    info_current = false;
  }
  if (points_.size() == 2) points_.erase(points_.begin());
  points_.push_back(st.force_points);
  // Posterior at the final linearisation.
  if (!info_current) information();
  info.take_inverse(P_);  // exactly symmetric
  if (regular && noise_.learns_positions() && !noise_.uses_innovations()) {
    evidence_.squared = per_sensor_squares(residual.at(st), residual.position_noise());
    SpreadCache& c = spread_cache_;
    if (c.tangents != lin.id || where.sample - c.sample >= kSpreadAge || c.t.size() != ns_) {
      c.t = spread(lin, ns_, P_.topLeftCorner(f, f));
      c.tangents = lin.id;
      c.sample = where.sample;
    }
    evidence_.coordinates = 3.0 - c.t.array();
  }
  evidence_.positions = regular && evidence_.squared.size() == ns_;
  // The walk seen through the sensors (H whitened; tr(H P H^T) = <H^T H, P>, no cubic product):
  // the directions they barely see (equivalent force sets) wander with model error, and
  // counted like the others they drove the learned intensity, and with it their wandering, up.
  const double seen = lin.HtH.trace();
  evidence_.walk = regular && gate == 1.0 && !rates_ && seen > 0.0;
  if (evidence_.walk)
    evidence_.process = ((lin.H * (x - x_prior).head(f)).squaredNorm() +
                         lin.HtH.cwiseProduct(P_.topLeftCorner(f, f) - P_before_.topLeftCorner(f, f)).sum()) /
                        seen;
  x_ = x;
  tau0_ = tau;
  ModelErrorCache& mc = model_cache_;
  if (regular && model_error_.active() &&
      (where.sample - mc.sample >= kModelErrorAge || gate != 1.0 || mc.covariance.rows() != f)) {
    mc.sample = where.sample;
    try {
      mc.covariance = model_error_.covariance(model_error_.sensitivity(
          q, forces(), tau, st, residual, lin, ridge, tracker.chord(), fixed_point_tolerance(tracker)));
    } catch (const ConvergenceError&) {  // keep the last allowance until the next
    }
  }
  u_.covariance = reported_covariance();
  lin.identify(u_.weakest_direction);
  u_.weakest_singular_value = lin.weakest_singular_value;
  u_.weakest_direction = lin.weakest_direction;
  last_cost_ = J;
  return st;
}

CTRFORCE_INLINE void IteratedKalman::refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                                   const Eigen::VectorXd& tau, const PcsState& st) {
  if (tracker.has_chord() && tracker.last_iterations() <= kChordIterations) return;
  const int nf = static_cast<int>(st.force_points.cols());
  const Eigen::MatrixXd chord =
      tracker.model().fixed_point_chord(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf), tau, st.force_points);
  if (chord.size() && chord.allFinite()) tracker.set_chord(chord);
}

CTRFORCE_INLINE void IteratedKalman::propagate(double dt) {
  const int f = 3 * nf_;
  const double q = noise_.omega_F() * noise_.omega_F() * dt;
  if (!rates_) {
    P_.diagonal().array() += q;
    return;
  }
  x_.head(f) += dt * x_.tail(f);
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(2 * f, 2 * f);
  Phi.topRightCorner(f, f).diagonal().setConstant(dt);
  P_ = (Phi * P_ * Phi.transpose()).eval();
  const double r = opt_.force_rate_noise * opt_.force_rate_noise;
  P_.topLeftCorner(f, f).diagonal().array() += q + r * dt * dt * dt / 3;
  P_.topRightCorner(f, f).diagonal().array() += r * dt * dt / 2;
  P_.bottomLeftCorner(f, f).diagonal().array() += r * dt * dt / 2;
  P_.bottomRightCorner(f, f).diagonal().array() += r * dt;
}

CTRFORCE_INLINE PcsState IteratedKalman::evaluate(PcsTracker& tracker, const SampleId& where, const Actuation& q,
                                                  const Eigen::VectorXd& x, const Eigen::VectorXd& tau,
                                                  int max_sweeps) const {
  return tracker.evaluate(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_), tau, where,
                          fixed_point_tolerance(tracker), max_sweeps);
}

CTRFORCE_INLINE auto IteratedKalman::linearise(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                               const Eigen::VectorXd& tau, const PcsState& st,
                                               const WhitenedResidual& residual) -> Linear {
  ++u_.linearisations;
  const long id = ++tangents_made_;
  const pcs::Tangents t =
      tracker.model().tangents(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_), tau, st.force_points);
  const int f = 3 * nf_;
  tracker.set_prediction(t.force_points.leftCols(f), t.force_points.middleCols(f, n_));
  Linear lin = Linear::from(t, st, residual, nf_);
  lin.id = id;
  return lin;
}

CTRFORCE_INLINE Eigen::VectorXd IteratedKalman::spread(const Linear& lin, int sensors, const Eigen::MatrixXd& P) {
  const auto H = lin.H.topRows(3 * sensors);
  const Eigen::MatrixXd HP = H * P;
  Eigen::VectorXd out(sensors);
  for (int k = 0; k < sensors; ++k) out(k) = HP.middleRows<3>(3 * k).cwiseProduct(H.middleRows<3>(3 * k)).sum();
  return out;
}

CTRFORCE_INLINE Eigen::MatrixXd IteratedKalman::force_prior(double dt, const Linear& lin) {
  const Eigen::MatrixXd& HtH = lin.HtH;
  const int f = 3 * nf_;
  const double s2 = opt_.force_prior_std * opt_.force_prior_std, w = noise_.omega_F(), q = w * w * dt;
  if (!(s2 > 0.0)) return Eigen::MatrixXd::Zero(f, f);
  PriorCache& c = prior_cache_;
  const double held = anchored_ && q > 0.0 ? q / (s2 * (s2 + q)) : 0.0;
  auto with_held = [&] {
    Eigen::MatrixXd out = c.weight;
    out.diagonal().array() += held;
    return out;
  };
  // Kept with the tangents (they also fix the noise H is whitened by).
  if (c.tangents == lin.id && c.anchored == anchored_ && c.weight.rows() == f) return with_held();
  c.tangents = lin.id;
  c.anchored = anchored_;
  if (!anchored_) {
    c.weight = Eigen::MatrixXd::Identity(f, f) / s2;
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
    c.weight.noalias() = Binv * Binv * (1.0 / s2);
  }
  return with_held();
}

CTRFORCE_INLINE double IteratedKalman::innovation_statistics(const Linear& lin, const Eigen::MatrixXd& P_inv,
                                                             const Eigen::MatrixXd& ridge,
                                                             const solver::SpdFactor& info) {
  const int f = 3 * nf_;
  const Eigen::VectorXd& nu = lin.r;
  Eigen::VectorXd b = Eigen::VectorXd::Zero(P_inv.rows());
  b.head(f).noalias() = lin.H.transpose() * nu;
  const double m = static_cast<double>(nu.size()), nn = nu.squaredNorm();
  auto nis_from = [&](const solver::SpdFactor& factor) { return std::max(0.0, nn - b.dot(factor.solve(b))) / m; };
  u_.normalized_innovation = nis_from(info);
  if (!(opt_.innovation_gate > 0.0) || !(u_.normalized_innovation > opt_.innovation_gate)) return 1.0;
  double scale = 1.0, value = u_.normalized_innovation;
  for (int k = 0; k < 4 && value > 1.0 && scale < kMaxPriorScale; ++k) {
    scale = std::min(scale * value, kMaxPriorScale);
    Eigen::MatrixXd A = P_inv / scale;
    A.topLeftCorner(f, f) += lin.HtH + ridge;
    const solver::SpdFactor factor(A);
    if (!factor.ok()) break;  // the scale reached so far
    value = nis_from(factor);
  }
  return scale;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_IEKF

}  // namespace ctrforce
