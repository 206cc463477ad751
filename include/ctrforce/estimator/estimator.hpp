// ctrforce — the streaming Estimator facade: validates each sample, keeps time, runs the
// estimation method on the tracked PCS model and returns the estimate.
#pragma once

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/errors.hpp"
#include "ctrforce/estimator/kpcs_observer.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

/// Streaming force and shape estimator: owns a PCS model and the switched observer. Feed one
/// sample at a time; not thread-safe (one per thread).
class Estimator {
 public:
  Estimator(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
            ObserverOptions observer = {}, PcsOptions pcs = {})
      : tracker_(PcsModel(std::move(robot), std::move(force_fractions), std::move(sensor_fractions), pcs)),
        opt_(validated(observer)),
        observer_(opt_, tracker_.model().force_count(), tracker_.model().robot().tube_count(),
                  tracker_.model().sensor_count()) {
    if (tracker_.model().force_count() < 1) throw InputError("Estimator: need at least one force location");
    if (tracker_.model().sensor_count() < 1) throw InputError("Estimator: need at least one sensor location");
    reset();
  }

  const PcsModel& model() const { return tracker_.model(); }
  const ObserverOptions& options() const { return opt_; }
  const ObserverMode& mode() const { return observer_.mode(); }
  int mode_count() const { return observer_.mode().index + (started_ ? 1 : 0); }
  long samples() const { return sample_; }

  /// Back to the force-free start.
  void reset() {
    started_ = false;
    sample_ = 0;
    tracker_.reset();
    observer_ = KpcsObserver(opt_, model().force_count(), model().robot().tube_count(), model().sensor_count());
    last_q_ = Actuation{};
  }

  /// Process one sample: time t (s, non-decreasing), actuation q, measured sensor positions
  /// (3, NS) in the base frame. Returns the estimate after the update.
  Estimate update(double t, const Actuation& q, const Eigen::Matrix3Xd& measured) {
    const std::string sample_name = "sample " + std::to_string(sample_ + 1);
    q.validate(model().robot(), sample_name);
    if (measured.cols() != model().sensor_count())
      throw InputError(sample_name + ": expected " + std::to_string(model().sensor_count()) + " sensor positions, got " +
                       std::to_string(measured.cols()));
    if (!measured.allFinite() || !std::isfinite(t)) throw InputError(sample_name + ": non-finite time or position");
    if (started_ && t < t_)
      throw InputError(sample_name + ": time " + Robot::num(t) + " goes backwards (previous " + Robot::num(t_) + ")");
    ++sample_;
    const bool first = !started_;
    if (first) {
      observer_.start(tracker_, q, sample_);
      started_ = true;
    }
    const double dt = first ? opt_.default_dt : t - t_;
    t_ = t;
    std::ostringstream where;
    where.precision(3);
    where << "sample " << sample_ << " (t = " << t << ")";
    const PcsState after = observer_.update(tracker_, sample_, where.str(), dt, q, measured);
    last_q_ = q;
    Estimate e;
    e.t = t;
    e.sample = sample_;
    e.forces = observer_.forces();
    e.tau0 = observer_.tau0();
    e.tip = after.tip;
    e.sensors = after.sensor_points;
    e.residual = std::sqrt((measured - after.sensor_points).colwise().squaredNorm().mean());
    e.distal_torsion = after.tau_L.lpNorm<Eigen::Infinity>();
    e.force_diffusion = observer_.force_diffusion(after);
    e.mode = observer_.mode().index;
    return e;
  }

  /// Dense estimated backbone (s, positions, rotations) at the last sample.
  PcsState shape() const {
    if (!started_) throw InputError("Estimator::shape: no sample processed yet");
    return tracker_.shape(last_q_, observer_.forces(), observer_.tau0());
  }

 private:
  static ObserverOptions validated(const ObserverOptions& o) {
    o.validate();
    return o;
  }

  PcsTracker tracker_;
  ObserverOptions opt_;
  KpcsObserver observer_;
  bool started_ = false;
  long sample_ = 0;
  double t_ = 0.0;
  Actuation last_q_;
};

}  // namespace ctrforce
