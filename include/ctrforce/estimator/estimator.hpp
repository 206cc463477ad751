// ctrforce — the streaming Estimator facade: validates each sample, keeps time, runs the
// estimation method on the tracked PCS model and returns the estimate.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/estimator/iekf.hpp"
#include "ctrforce/estimator/kpcs_observer.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

/// Streaming force and shape estimator: owns a PCS model and the estimation method
/// (ObserverOptions::method). Feed one sample at a time; not thread-safe (one per thread). A
/// sample without usable positions (non-finite: a tracker dropout) is predicted through, one
/// whose update finds no equilibrium holds the estimate; Estimate::status says which. Only a
/// run that cannot start (the first sample's unloaded torsion solve) throws.
class Estimator {
 public:
  /// Resource limits, checked before anything is allocated: every force location adds three
  /// observer states, and the gain's Lyapunov solve grows with the cube of the state count.
  static constexpr std::size_t kMaxForceLocations = 64;
  static constexpr std::size_t kMaxSensors = 256;

  /// `sensor_offsets_m` (3, NS) or empty: the tracked points off the backbone (TrackerFrame).
  Estimator(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
            ObserverOptions observer = {}, PcsOptions pcs = {}, Eigen::Matrix3Xd sensor_offsets_m = {});
  /// On a model made elsewhere, for example a line load's (PcsModel::with_load_basis).
  Estimator(PcsModel model, ObserverOptions observer);
  /// A line load as one uniform patch at an unknown place (`--forces patch`,
  /// estimator/load_patch.hpp): the force is its resultant, Estimate::line its centroid and
  /// extent. The iekf only.
  static Estimator patch_load(Robot robot, std::vector<double> sensor_fractions, ObserverOptions observer = {},
                              PcsOptions pcs = {}, Eigen::Matrix3Xd sensor_offsets_m = {}) {
    observer.patch_load = true;
    const double c = LoadPatch::kStartCentre, e = LoadPatch::kStartExtent;
    return Estimator(
        PcsModel(std::move(robot), LoadPatch::fractions(c, e, 1.0, 0.0),
                 limited(std::move(sensor_fractions), "sensors", kMaxSensors), pcs, std::move(sensor_offsets_m)),
        observer);
  }
  /// A distributed load in `functions` hats over the robot (`--forces line:K`,
  /// pcs/load_basis.hpp): the forces are its coefficients, Estimate::line what they say.
  static Estimator line_load(Robot robot, int functions, std::vector<double> sensor_fractions,
                             ObserverOptions observer = {}, PcsOptions pcs = {},
                             Eigen::Matrix3Xd sensor_offsets_m = {}) {
    return Estimator(PcsModel(std::move(robot), {}, limited(std::move(sensor_fractions), "sensors", kMaxSensors), pcs,
                              std::move(sensor_offsets_m))
                         .with_load_basis(pcs::LoadBasis::hats(functions)),
                     observer);
  }

  const PcsModel& model() const { return tracker_.model(); }
  const ObserverOptions& options() const { return opt_; }
  EstimatorMethod method() const { return opt_.method; }
  /// The switched observer's current mode (an empty mode for methods without modes).
  const ObserverMode& mode() const;
  int mode_count() const { return mode().index + (started_ ? 1 : 0); }
  long samples() const { return sample_; }

  /// Back to the force-free start.
  void reset();

  /// Process one sample: time t (s, non-decreasing), actuation q, measured sensor positions
  /// (3, NS) in the base frame (non-finite entries: a dropout) and, optionally, sensor
  /// orientations (4, NS) as quaternions qw, qx, qy, qz (sensor to base; the coil axis is the
  /// sensor's z; a non-finite or zero column: none for that sensor). Returns the estimate.
  Estimate update(double t, const Actuation& q, const Eigen::Matrix3Xd& measured,
                  const Eigen::Matrix4Xd& orientations = Eigen::Matrix4Xd());

  /// Dense estimated backbone (s, positions, rotations) at the last sample.
  PcsState shape() const;

 private:
  static std::vector<double> limited(std::vector<double> v, const char* what, std::size_t max);

  /// RMS distance over the sensors with finite measurements (0 if none).
  static double residual(const Eigen::Matrix3Xd& measured, const Eigen::Matrix3Xd& model);

  /// The method's prediction at q; where the model has no equilibrium there either, the last
  /// estimated state (the first sample has none: the run cannot start).
  PcsState predict_or_hold(const SampleId& where, double dt, const Actuation& q);

  static ObserverOptions validated(const ObserverOptions& o) {
    o.validate();
    return o;
  }

  /// The registry of methods: one line per method.
  std::unique_ptr<EstimationMethod> make_method() const;

  PcsTracker tracker_;
  ObserverOptions opt_;
  std::unique_ptr<EstimationMethod> method_;
  bool started_ = false;
  long sample_ = 0;
  double t_ = 0.0;
  Actuation last_q_;
  PcsState last_state_;
  bool have_state_ = false;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_ESTIMATOR)
CTRFORCE_INLINE Estimator::Estimator(Robot robot, std::vector<double> force_fractions,
                                     std::vector<double> sensor_fractions, ObserverOptions observer, PcsOptions pcs,
                                     Eigen::Matrix3Xd sensor_offsets_m)
    : Estimator(
          PcsModel(std::move(robot), limited(std::move(force_fractions), "force locations", kMaxForceLocations),
                   limited(std::move(sensor_fractions), "sensors", kMaxSensors), pcs, std::move(sensor_offsets_m)),
          observer) {}

CTRFORCE_INLINE Estimator::Estimator(PcsModel model, ObserverOptions observer)
    : tracker_(std::move(model)), opt_(validated(observer)) {
  if (static_cast<std::size_t>(tracker_.model().point_count()) > kMaxForceLocations)
    throw InputError("Estimator: " + std::to_string(tracker_.model().point_count()) + " force points (at most " +
                     std::to_string(kMaxForceLocations) + " are supported)");
  if (opt_.patch_load &&
      (opt_.method != EstimatorMethod::Iekf || opt_.locate_forces || opt_.force_rate_noise > 0 ||
       tracker_.model().point_count() != LoadPatch::kPoints || !tracker_.model().load_basis().empty()))
    throw InputError(
        "Estimator: a load patch (--forces patch) needs method = \"iekf\", no located contacts and no "
        "force-rate states");
  if (tracker_.model().force_count() < 1) throw InputError("Estimator: need at least one force location");
  if (tracker_.model().sensor_count() < 1) throw InputError("Estimator: need at least one sensor location");
  reset();
}

CTRFORCE_INLINE PcsState Estimator::shape() const {
  if (!started_) throw InputError("Estimator::shape: no sample processed yet");
  const Eigen::VectorXd s = method_->locations();
  if (!s.size()) return tracker_.shape(last_q_, method_->forces(), method_->tau0());
  if (opt_.patch_load) {
    const double L = last_q_.robot_length();
    const std::vector<double> at = LoadPatch::fractions(s(0), s(1), L, 1e-9);
    return tracker_.shape(last_q_, LoadPatch::point_forces(method_->forces().col(0)), method_->tau0(), &at);
  }
  std::vector<double> fractions(static_cast<std::size_t>(s.size()));
  for (Eigen::Index k = 0; k < s.size(); ++k) fractions[k] = std::clamp(s(k) / last_q_.robot_length(), 1e-9, 1.0);
  return tracker_.shape(last_q_, method_->forces(), method_->tau0(), &fractions);
}

CTRFORCE_INLINE const ObserverMode& Estimator::mode() const {
  static const ObserverMode none{};
  const ObserverMode* m = method_->mode();
  return m ? *m : none;
}

CTRFORCE_INLINE void Estimator::reset() {
  started_ = false;
  sample_ = 0;
  tracker_.reset();
  method_ = make_method();
  last_q_ = Actuation{};
  have_state_ = false;
}

CTRFORCE_INLINE Estimate Estimator::update(double t, const Actuation& q, const Eigen::Matrix3Xd& measured,
                                           const Eigen::Matrix4Xd& orientations) {
  const std::string sample_name = "sample " + std::to_string(sample_ + 1);
  q.validate(model().robot(), sample_name);
  if (measured.cols() != model().sensor_count())
    throw InputError(sample_name + ": expected " + std::to_string(model().sensor_count()) + " sensor positions, got " +
                     std::to_string(measured.cols()));
  if (orientations.cols() != 0 && orientations.cols() != model().sensor_count())
    throw InputError(sample_name + ": expected " + std::to_string(model().sensor_count()) +
                     " sensor orientations, got " + std::to_string(orientations.cols()));
  SensorReadings readings{measured,
                          orientations.cols() ? axes_from_quaternions(orientations, sample_name) : Eigen::Matrix3Xd()};
  if (!std::isfinite(t)) throw InputError(sample_name + ": non-finite time");
  if (started_ && t < t_)
    throw InputError(sample_name + ": time " + Robot::num(t) + " goes backwards (previous " + Robot::num(t_) + ")");
  ++sample_;
  const bool first = !started_;
  if (first) {
    method_->start(tracker_, q, sample_);
    started_ = true;
  }
  const double dt = first ? opt_.default_dt : t - t_;
  t_ = t;
  const SampleId where{sample_, t};
  SampleStatus status = SampleStatus::Ok;
  PcsState after;
  if (!measured.allFinite()) {
    status = SampleStatus::Predicted;
    after = predict_or_hold(where, dt, q);
  } else {
    try {
      after = method_->update(tracker_, where, dt, q, readings);
    } catch (const ConvergenceError&) {
      status = SampleStatus::NoEquilibrium;
      after = predict_or_hold(where, dt, q);
    }
  }
  last_q_ = q;
  last_state_ = after;
  have_state_ = true;
  Estimate e;
  e.t = t;
  e.sample = sample_;
  e.status = status;
  e.forces = method_->forces();
  e.tau0 = method_->tau0();
  e.tip = after.tip;
  e.sensors = after.sensor_points;
  e.residual = residual(measured, after.sensor_points);
  e.distal_torsion = after.tau_L.lpNorm<Eigen::Infinity>();
  e.force_diffusion = method_->force_diffusion(after);
  e.mode = mode().index;
  e.locations = method_->locations();
  if (const ForceUncertainty* u = method_->uncertainty()) {
    const Eigen::Index f = 3 * e.forces.cols(), nl = e.locations.size();
    e.force_covariance = u->covariance.topLeftCorner(f, f);
    if (nl && u->covariance.rows() == f + nl)
      e.location_std = u->covariance.diagonal().tail(nl).cwiseMax(0.0).cwiseSqrt();
    e.normalized_innovation = status == SampleStatus::Ok ? u->normalized_innovation : 0.0;
    e.weakest_singular_value = u->weakest_singular_value;
    e.weakest_direction = u->weakest_direction;
    e.position_noise = u->position_noise;
    e.omega_F = u->omega_F;
    e.linearisations = u->linearisations;
    e.evaluations = u->evaluations;
  }
  if (!model().load_basis().empty())
    e.line = LineLoadEstimate::of(model().load_basis(), q.robot_length(), e.forces, e.force_covariance);
  if (opt_.patch_load) {
    const Eigen::MatrixXd cov = method_->uncertainty() ? method_->uncertainty()->covariance : Eigen::MatrixXd();
    e.line = LineLoadEstimate::patch(e.forces.col(0), e.locations(0), e.locations(1), cov, q.robot_length());
    e.locations.resize(0);
    e.location_std.resize(0);
  }
  return e;
}

CTRFORCE_INLINE std::vector<double> Estimator::limited(std::vector<double> v, const char* what, std::size_t max) {
  if (v.size() > max)
    throw InputError("Estimator: " + std::to_string(v.size()) + " " + what + " (at most " + std::to_string(max) +
                     " are supported)");
  return v;
}

CTRFORCE_INLINE double Estimator::residual(const Eigen::Matrix3Xd& measured, const Eigen::Matrix3Xd& model) {
  double sum = 0.0;
  int count = 0;
  for (Eigen::Index k = 0; k < measured.cols(); ++k)
    if (measured.col(k).allFinite()) {
      sum += (measured.col(k) - model.col(k)).squaredNorm();
      ++count;
    }
  return count ? std::sqrt(sum / count) : 0.0;
}

CTRFORCE_INLINE PcsState Estimator::predict_or_hold(const SampleId& where, double dt, const Actuation& q) {
  try {
    return method_->predict(tracker_, where, dt, q);
  } catch (const ConvergenceError&) {
    if (!have_state_) throw;
    return last_state_;
  }
}

CTRFORCE_INLINE std::unique_ptr<EstimationMethod> Estimator::make_method() const {
  const int nf = opt_.patch_load ? 1 : model().force_count(), n = model().robot().tube_count();
  const int ns = model().sensor_count();
  switch (opt_.method) {
    case EstimatorMethod::Kpcs: return std::make_unique<KpcsObserver>(opt_, nf, n, ns);
    case EstimatorMethod::Iekf: return std::make_unique<IteratedKalman>(opt_, nf, n, ns);
  }
  throw InputError("Estimator: unknown method");
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_ESTIMATOR

}  // namespace ctrforce
