// ctrforce — what one iekf update tells the learner about the tracker noise, by the estimator
// noise_learning names (estimator/noise_learner.hpp): the second differences and the misfit
// outside the loads' reach (differences, noise_differences.hpp), or the post-fit residuals over
// the coordinates the fit left (residual). The innovation estimator's evidence is taken before
// the iterations, in IteratedKalman::update_from.
#pragma once

#include <Eigen/Dense>

#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/noise_differences.hpp"
#include "ctrforce/estimator/noise_learner.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/pcs/types.hpp"

namespace ctrforce {

class PositionEvidence {
 public:
  void reset() {
    differences_.reset();
    out_of_space_ = ResidualOutOfSpace{};
    spread_ = SensorSpread{};
  }

  /// Before the iterations: the prior's evaluation (the last forces at this actuation).
  void prior(const PcsState& st) { prior_points_ = st.sensor_points; }

  /// After them, at the posterior `st` with force covariance P: sets e.squared and
  /// e.coordinates (and e.out_*) where there is evidence; `jump`: the innovation gate fired.
  void collect(const NoiseLearner& noise, const ReducedLinearisation& lin, const WhitenedResidual& residual,
               const PcsState& st, const SensorReadings& measured, const Eigen::MatrixXd& P, bool jump, long sample,
               long spread_age, int sensors, NoiseEvidence& e) {
    if (!noise.learns_positions() || noise.uses_innovations()) return;
    if (noise.uses_differences()) {
      if (differences_.observe(measured.positions, prior_points_, st.sensor_points, jump, residual.position_noise(),
                               e.squared))
        e.coordinates = Eigen::VectorXd::Constant(sensors, NoiseDifferences::kCoordinates);
      out_of_space_.observe(lin, residual.at(st).cwiseProduct(residual.row_noise()), sensors, e.out_squared,
                            e.out_coordinates);
      return;
    }
    e.squared = NoiseEvidence::per_sensor_squares(residual.at(st), residual.position_noise());
    e.coordinates = 3.0 - spread_.at(lin, sensors, P, sample, spread_age).array();
  }

 private:
  NoiseDifferences differences_;
  ResidualOutOfSpace out_of_space_;
  SensorSpread spread_;  // the residual estimator's: the estimate's spread at the sensors
  Eigen::Matrix3Xd prior_points_;
};

}  // namespace ctrforce
