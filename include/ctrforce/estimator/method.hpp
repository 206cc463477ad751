// ctrforce — the interface of an estimation method behind the Estimator facade. The facade
// owns the sample loop, validation, time and outputs; a method owns its state and its update
// on the tracked PCS model. A new method is one more type implementing this, plus its entry
// in EstimatorMethod and make_estimation_method.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

enum class EstimatorMethod {
  Kpcs,  ///< the paper's switched stochastic observer (eq. 18, Theorem 3)
};

class EstimationMethod {
 public:
  virtual ~EstimationMethod() = default;
  /// First sample: set up the state at actuation q (force-free start).
  virtual void start(PcsTracker& tracker, const Actuation& q, long sample) = 0;
  /// One sample (dt >= 0 since the previous); returns the model state at the new estimate.
  /// `where` names the sample in errors.
  virtual PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                          const Eigen::Matrix3Xd& measured) = 0;
  virtual Eigen::Matrix3Xd forces() const = 0;  ///< (3, NF), N, base frame
  virtual Eigen::VectorXd tau0() const = 0;     ///< (n), 1/m
  /// ||Omega_F|| of eq. 12 at a state.
  virtual double force_diffusion(const PcsState& state) const = 0;
  /// The switched observer's current mode (methods without modes: nullptr).
  virtual const ObserverMode* mode() const { return nullptr; }
};

}  // namespace ctrforce
