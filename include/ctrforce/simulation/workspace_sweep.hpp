// ctrforce — what a tracker records at independent configurations of a workspace sweep (the
// calibration's input, `ctrforce sweep --simulate`): each configuration solved afresh on its
// stable branch (load continuation from zero; no path between them, unlike simulate()), the
// tracked points (sensor offsets of the tracker frame) in the tracker's frame and units, the
// tracker noise of simulate() (3-D RMS per sensor), the encoders' readings.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/backbone.hpp"
#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/simulate.hpp"

namespace ctrforce {

struct WorkspaceSweepOptions {
  std::vector<double> sensors;                          ///< fractions of beta_1
  TrackerFrame frame;                                   ///< the truth's tracker front end (identity: base frame, m)
  double noise_rms_3d = 0.0;                            ///< m, 3-D RMS per sensor
  unsigned seed = 0;                                    ///< the noise's
  Eigen::Vector3d tip_force = Eigen::Vector3d::Zero();  ///< known tip load, N, base frame (zero: none)
};

/// The sweep as a tracker wrote it, N rows, in the tracker's frame and units.
struct WorkspaceSweep {
  Eigen::MatrixXd encoders;  ///< (N, 2n) the actuation the encoders read (model minus encoder zeros)
  Eigen::MatrixXd measured;  ///< (N, 3 NS) with noise
  Eigen::MatrixXd truth;     ///< (N, 3 NS) noise-free
};

/// `q` (N, 2n): the configurations in the model's conventions. ConvergenceError naming the
/// configuration with no stable equilibrium.
CTRFORCE_INLINE WorkspaceSweep simulate_sweep(const Robot& truth_robot, const Eigen::MatrixXd& q,
                                              const WorkspaceSweepOptions& o, CosseratOptions options);

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_WORKSPACE_SWEEP)
CTRFORCE_INLINE WorkspaceSweep simulate_sweep(const Robot& truth_robot, const Eigen::MatrixXd& q,
                                              const WorkspaceSweepOptions& o, CosseratOptions options) {
  const int n = truth_robot.tube_count();
  const auto N = q.rows(), ns = static_cast<Eigen::Index>(o.sensors.size());
  if (q.cols() != 2 * n)
    throw InputError("simulate_sweep: expected configurations of " + std::to_string(2 * n) + " values, got " +
                     std::to_string(q.cols()));
  if (ns == 0) throw InputError("simulate_sweep: no sensors");
  o.frame.check_sizes(static_cast<int>(ns), n, "simulate_sweep: tracker");
  if (!(o.noise_rms_3d >= 0.0) || !o.tip_force.allFinite())
    throw InputError("simulate_sweep: noise_rms_3d must be >= 0 and the tip force finite");
  CosseratSolver solver(truth_robot, options);
  TrackerNoise noise(o.noise_rms_3d, o.seed);
  WorkspaceSweep out{Eigen::MatrixXd(N, 2 * n), Eigen::MatrixXd(N, 3 * ns), Eigen::MatrixXd(N, 3 * ns)};
  const bool loaded = o.tip_force.squaredNorm() > 0.0;
  for (Eigen::Index j = 0; j < N; ++j) {
    const std::string where = "configuration " + std::to_string(j + 1);
    const Actuation a = Actuation::from_q(q.row(j).transpose(), n);
    a.validate(truth_robot, where);
    const CosseratResult res = solver.try_solve(a, loaded ? Loads::tip(o.tip_force, a.robot_length()) : Loads{});
    if (!res.converged())
      throw ConvergenceError(where + ": no stable equilibrium (" + res.message + ")", res.residual, res.iterations);
    const Eigen::Matrix3Xd P = tracked_points(res.s, res.position, res.rotation, res.twist.row(0).transpose(),
                                              a.robot_length(), o.sensors, o.frame.sensor_offsets_m)
                                   .positions;
    Eigen::Matrix3Xd seen = P;
    noise.add(seen);
    const Eigen::Matrix3Xd truth_log = o.frame.positions_to_log(P), seen_log = o.frame.positions_to_log(seen);
    out.truth.row(j) = Eigen::Map<const Eigen::RowVectorXd>(truth_log.data(), 3 * ns);
    out.measured.row(j) = Eigen::Map<const Eigen::RowVectorXd>(seen_log.data(), 3 * ns);
    const Actuation enc = o.frame.actuation_to_log(a);
    out.encoders.row(j) << enc.alpha.transpose(), enc.beta.transpose();
  }
  return out;
}
#endif

}  // namespace ctrforce
