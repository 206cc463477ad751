// ctrforce — simulated tracker logs with Cosserat ground truth (the paper's sec. 5 scenarios).
#pragma once

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/backbone.hpp"
#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/branch.hpp"
#include "ctrforce/simulation/scenario.hpp"

namespace ctrforce {

/// The simulated tracker's noise: Gaussian, `rms_3d` (m) the 3-D RMS per sensor, so rms_3d /
/// sqrt(3) per coordinate, from one seeded generator (positions and orientations draw from it
/// in sample order).
class TrackerNoise {
 public:
  TrackerNoise(double rms_3d, unsigned seed) : sigma_(rms_3d / std::sqrt(3.0)), rng_(seed) {}
  /// Noise on every coordinate of `points` (3, K), m.
  void add(Eigen::Matrix3Xd& points) {
    if (!(sigma_ > 0)) return;
    for (Eigen::Index j = 0; j < points.cols(); ++j)
      for (int c = 0; c < 3; ++c) points(c, j) += sigma_ * standard();
  }
  /// One standard normal draw of the same generator.
  double standard() { return gauss_(rng_); }

 private:
  double sigma_;
  std::mt19937 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

/// Cosserat ground truth along a scenario, sample by sample, on stable equilibria (a
/// StableBranchFollower, see branch.hpp): snaps are where the followed stable branch ends; the
/// sample says so (`snapped`, the tip jump, the energy released). `truth_robot` gives the physics (e.g. a perturbed
/// copy for model mismatch). `on_sample` sees every sample as soon as it exists; a failed solve throws ConvergenceError
/// naming the sample after everything before it was delivered.
CTRFORCE_INLINE void simulate(const Robot& truth_robot, const Scenario& sc,
                              const std::function<void(const SimulatedSample&)>& on_sample,
                              CosseratOptions options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SIMULATE)
CTRFORCE_INLINE void simulate(const Robot& truth_robot, const Scenario& sc,
                              const std::function<void(const SimulatedSample&)>& on_sample, CosseratOptions options) {
  sc.validate(truth_robot);
  StableBranchFollower follower(truth_robot, options);
  const std::vector<Actuation> path = sc.path();
  TrackerNoise noise(sc.noise_rms_3d, sc.noise_seed);
  std::vector<LoadState> load_state(sc.loads.size());
  for (std::size_t j = 0; j < sc.loads.size(); ++j) load_state[j].rng.seed(load_seed(sc.loads[j]));
  for (std::size_t k = 0; k < path.size(); ++k) {
    SimulatedSample s;
    s.t = k * sc.dt;
    s.q = path[k];
    const LoadSample at{s.t, static_cast<long>(k), static_cast<long>(path.size()), sc.dt, s.q.robot_length()};
    for (std::size_t j = 0; j < sc.loads.size(); ++j)
      s.true_force += apply_load(sc.loads[j], at, load_state[j], s.loads);
    try {
      BranchSample b = follower.advance(s.q, s.loads, k + 1 < path.size() ? &path[k + 1] : nullptr);
      s.truth = std::move(b.truth);
      s.snapped = b.snapped;
      s.tip_jump_m = b.tip_jump_m;
      s.snap_energy_released_j = b.energy_released_j;
    } catch (const ConvergenceError& e) {
      throw ConvergenceError("sample " + std::to_string(k + 1) + " (t = " + Robot::num(s.t) + "): " + e.what(),
                             e.residual(), e.iterations());
    }
    s.true_tip = s.truth.tip_position();
    const TrackedPoints tracked = tracked_points(s.truth.s, s.truth.position, s.truth.rotation,
                                                 s.truth.twist.row(0).transpose(), s.q.robot_length(), sc.sensors);
    s.true_sensors = tracked.positions;
    const auto ns = s.true_sensors.cols();
    s.measured = s.true_sensors;
    noise.add(s.measured);
    if (sc.orientations) {
      s.measured_orientations.resize(4, ns);
      for (Eigen::Index j = 0; j < ns; ++j) {
        // The inner tube's material frame: the Bishop frame turned by its twist theta_1.
        Eigen::Quaterniond r(tracked.frames[static_cast<std::size_t>(j)]);
        if (sc.orientation_noise_rms_3d > 0) {
          Eigen::Vector3d v;
          for (int c = 0; c < 3; ++c) v(c) = sc.orientation_noise_rms_3d / std::sqrt(3.0) * noise.standard();
          if (v.norm() > 0) r = Eigen::Quaterniond(Eigen::AngleAxisd(v.norm(), v.normalized())) * r;
        }
        if (r.w() < 0) r.coeffs() *= -1.0;  // one sign convention: qw >= 0
        s.measured_orientations.col(j) << r.w(), r.x(), r.y(), r.z();
      }
    }
    on_sample(s);
  }
}
#endif

}  // namespace ctrforce
