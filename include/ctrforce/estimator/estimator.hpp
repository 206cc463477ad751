// ctrforce — the streaming Estimator facade: validates each sample, keeps time, runs the
// estimation method on the tracked PCS model and returns the estimate.
#pragma once

#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/errors.hpp"
#include "ctrforce/estimator/kpcs_observer.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

/// Streaming force and shape estimator: owns a PCS model and the switched observer. Feed one
/// sample at a time; not thread-safe (one per thread).
class Estimator {
 public:
  /// Resource limits, checked before anything is allocated: every force location adds three
  /// observer states, and the gain's Lyapunov solve grows with the cube of the state count.
  static constexpr std::size_t kMaxForceLocations = 64;
  static constexpr std::size_t kMaxSensors = 256;

  Estimator(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
            ObserverOptions observer = {}, PcsOptions pcs = {}, EstimatorMethod method = EstimatorMethod::Kpcs)
      : tracker_(PcsModel(std::move(robot), limited(std::move(force_fractions), "force locations", kMaxForceLocations),
                          limited(std::move(sensor_fractions), "sensors", kMaxSensors), pcs)),
        opt_(validated(observer)),
        method_kind_(method) {
    if (tracker_.model().force_count() < 1) throw InputError("Estimator: need at least one force location");
    if (tracker_.model().sensor_count() < 1) throw InputError("Estimator: need at least one sensor location");
    reset();
  }

  const PcsModel& model() const { return tracker_.model(); }
  const ObserverOptions& options() const { return opt_; }
  EstimatorMethod method() const { return method_kind_; }
  /// The switched observer's current mode (an empty mode for methods without modes).
  const ObserverMode& mode() const {
    static const ObserverMode none{};
    const ObserverMode* m = method_->mode();
    return m ? *m : none;
  }
  int mode_count() const { return mode().index + (started_ ? 1 : 0); }
  long samples() const { return sample_; }

  /// Back to the force-free start.
  void reset() {
    started_ = false;
    sample_ = 0;
    tracker_.reset();
    method_ = make_method();
    last_q_ = Actuation{};
  }

  /// Process one sample: time t (s, non-decreasing), actuation q, measured sensor positions
  /// (3, NS) in the base frame. Returns the estimate after the update.
  Estimate update(double t, const Actuation& q, const Eigen::Matrix3Xd& measured) {
    const std::string sample_name = "sample " + std::to_string(sample_ + 1);
    q.validate(model().robot(), sample_name);
    if (measured.cols() != model().sensor_count())
      throw InputError(sample_name + ": expected " + std::to_string(model().sensor_count()) +
                       " sensor positions, got " + std::to_string(measured.cols()));
    if (!measured.allFinite() || !std::isfinite(t)) throw InputError(sample_name + ": non-finite time or position");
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
    const PcsState after = method_->update(tracker_, SampleId{sample_, t}, dt, q, measured);
    last_q_ = q;
    Estimate e;
    e.t = t;
    e.sample = sample_;
    e.forces = method_->forces();
    e.tau0 = method_->tau0();
    e.tip = after.tip;
    e.sensors = after.sensor_points;
    e.residual = std::sqrt((measured - after.sensor_points).colwise().squaredNorm().mean());
    e.distal_torsion = after.tau_L.lpNorm<Eigen::Infinity>();
    e.force_diffusion = method_->force_diffusion(after);
    e.mode = mode().index;
    return e;
  }

  /// Dense estimated backbone (s, positions, rotations) at the last sample.
  PcsState shape() const {
    if (!started_) throw InputError("Estimator::shape: no sample processed yet");
    return tracker_.shape(last_q_, method_->forces(), method_->tau0());
  }

 private:
  static std::vector<double> limited(std::vector<double> v, const char* what, std::size_t max) {
    if (v.size() > max)
      throw InputError("Estimator: " + std::to_string(v.size()) + " " + what + " (at most " + std::to_string(max) +
                       " are supported)");
    return v;
  }

  static ObserverOptions validated(const ObserverOptions& o) {
    o.validate();
    return o;
  }

  /// The registry of methods: one line per method.
  std::unique_ptr<EstimationMethod> make_method() const {
    const int nf = model().force_count(), n = model().robot().tube_count(), ns = model().sensor_count();
    switch (method_kind_) {
      case EstimatorMethod::Kpcs: break;
    }
    return std::make_unique<KpcsObserver>(opt_, nf, n, ns);
  }

  PcsTracker tracker_;
  ObserverOptions opt_;
  EstimatorMethod method_kind_;
  std::unique_ptr<EstimationMethod> method_;
  bool started_ = false;
  long sample_ = 0;
  double t_ = 0.0;
  Actuation last_q_;
};

}  // namespace ctrforce
