// ctrforce — the interface of an estimation method behind the Estimator facade. The facade
// owns the sample loop, validation, time and outputs; a method owns its state and its update
// on the tracked PCS model. A new method is one more type implementing this, plus its entry
// in EstimatorMethod and make_estimation_method.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Core>

#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

/// What a method knows about its forces' uncertainty (methods with error bars).
struct ForceUncertainty {
  /// (3 NF, 3 NF), N^2; with located forces the load states' (4 NF: the arc lengths last, m^2).
  Eigen::MatrixXd covariance;
  double normalized_innovation = 0.0;
  double weakest_singular_value = 0.0;
  Eigen::VectorXd weakest_direction;  ///< (3 NF), unit
  int linearisations = 0;             ///< Gauss-Newton linearisations at the last sample
  int evaluations = 0;                ///< PCS evaluations at the last sample
  Eigen::VectorXd position_noise;     ///< (NS) tracker noise the last update weighed by, m
  double omega_F = 0.0;               ///< force random-walk intensity of its prediction, N/sqrt(s)
};

class EstimationMethod {
 public:
  virtual ~EstimationMethod() = default;
  /// First sample: set up the state at actuation q (force-free start).
  virtual void start(PcsTracker& tracker, const Actuation& q, long sample) = 0;
  /// One sample (dt >= 0 since the previous; finite positions); returns the model state at the
  /// new estimate. `where` names the sample in errors. Methods that do not use coil axes
  /// ignore SensorReadings::axes.
  virtual PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                          const SensorReadings& measured) = 0;
  virtual Eigen::Matrix3Xd forces() const = 0;  ///< (3, NF), N, base frame
  virtual Eigen::VectorXd tau0() const = 0;     ///< (n), 1/m
  /// (NF) each force's arc length, m, where the method locates its forces (empty: the forces
  /// sit at the model's fixed locations).
  virtual Eigen::VectorXd locations() const { return {}; }
  /// ||Omega_F|| of eq. 12 at a state.
  virtual double force_diffusion(const PcsState& state) const = 0;
  /// A sample without a usable measurement (or whose update found no equilibrium): carry the
  /// state to actuation q without it. Returns the model state there; the default holds the
  /// forces and torsions.
  virtual PcsState predict(PcsTracker& tracker, const SampleId& where, double /*dt*/, const Actuation& q) {
    return tracker.evaluate(q, forces(), tau0(), where);
  }
  /// The switched observer's current mode (methods without modes: nullptr).
  virtual const ObserverMode* mode() const { return nullptr; }
  /// Error bars and identifiability (methods without them: nullptr).
  virtual const ForceUncertainty* uncertainty() const { return nullptr; }
};

}  // namespace ctrforce
