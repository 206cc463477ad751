// ctrforce — the iekf's first update. The log can start far from the force-free model (the
// robot already in contact: tens of mm). One Gauss-Newton solve from F = 0 then follows the
// linearisation wherever it points, often to a large axial force on another equilibrium branch
// that explains a lateral deflection of a single tip point, and stays there. Continuation on
// the data instead: the MAP problem is solved for targets moving from the force-free sensor
// positions to the measured ones in steps of at most kStride, each from the last one's
// solution, so the estimate stays on the branch connected to the unloaded robot, as the loads
// were applied. Only the final solve, on the real measurement, updates the covariance: the
// intermediate targets carry no information. The direct solve from F = 0 runs too, and the
// lower MAP cost wins (with model error the connected branch need not be the one the data
// favour).
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"

namespace ctrforce {

/// The iekf's state between samples.
struct IekfState {
  Eigen::VectorXd x, tau0;  // x = [F (3 NF); dF/dt (3 NF, with rates)]
  Eigen::MatrixXd P;
  ReducedLinearisation last;             // tangents of the last linearisation, reused while they predict well
  ForceUncertainty u;                    // what the last sample reports
  std::vector<Eigen::Matrix3Xd> points;  // converged force points of the last two samples
  double cost = 0.0;                     // MAP cost at the last update's final iterate
};

class IekfStartUp {
 public:
  /// The largest move of the targets per step (m) and the most steps.
  static constexpr double kStride = 0.005;
  static constexpr int kMaxSteps = 16;

  /// One update of the filter on `readings` from its prior (the state), iterated from
  /// (x, tau) (null: the prior mean and the last torsions); ConvergenceError where none.
  using Update = std::function<PcsState(const SensorReadings&, const Eigen::VectorXd*, const Eigen::VectorXd*)>;
  /// The model at (x, tau) (the tracker's warm starts move there).
  using Evaluate = std::function<PcsState(const Eigen::VectorXd&, const Eigen::VectorXd&)>;

  /// The first sample's update by continuation (and directly), from the state start() left.
  static PcsState run(IekfState& s, const SensorReadings& measured, const Update& update, const Evaluate& evaluate);

  /// The first sample once more, from the prior start() left (x0, P0) but iterated from where
  /// run's full force prior found the forces, under the faded prior of every later sample:
  /// the full one shrinks a force the sensors see (a 0.2 N weight by a third at the 1 mm start
  /// noise) and claims the shrunk value to a few mN, which the following samples then undo
  /// only slowly. Keeps run's result `found` where the re-solve fails.
  static PcsState resolve_first(IekfState& s, const SensorReadings& measured, const Eigen::VectorXd& x0,
                                const Eigen::MatrixXd& P0, const PcsState& found, const Update& update);
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF_START_UP)
CTRFORCE_INLINE PcsState IekfStartUp::resolve_first(IekfState& s, const SensorReadings& measured,
                                                    const Eigen::VectorXd& x0, const Eigen::MatrixXd& P0,
                                                    const PcsState& found, const Update& update) {
  const Eigen::VectorXd xs = s.x, ts = s.tau0;
  const Eigen::MatrixXd P_found = s.P;
  const ForceUncertainty u_found = s.u;
  s.x = x0;
  s.P = P0;
  s.last.sample = -1;  // fresh tangents at the point found: run's were taken on the way there
  try {
    return update(measured, &xs, &ts);
  } catch (const ConvergenceError&) {
    s.x = xs;
    s.tau0 = ts;
    s.P = P_found;
    s.u = u_found;
    return found;
  }
}

CTRFORCE_INLINE PcsState IekfStartUp::run(IekfState& s, const SensorReadings& measured, const Update& update,
                                          const Evaluate& evaluate) {
  Eigen::Matrix3Xd h0;
  try {
    h0 = evaluate(s.x, s.tau0).sensor_points;
  } catch (const ConvergenceError&) {
    return update(measured, nullptr, nullptr);
  }
  const Eigen::Matrix3Xd gap = measured.positions - h0;
  const int steps = gap.allFinite() && gap.cols() == h0.cols()
                        ? static_cast<int>(std::ceil(gap.colwise().norm().maxCoeff() / kStride))
                        : 1;
  if (steps <= 1) return update(measured, nullptr, nullptr);
  const int k_max = std::min(steps, kMaxSteps);
  const Eigen::VectorXd x0 = s.x, tau_0 = s.tau0;
  const Eigen::MatrixXd P0 = s.P;
  auto prior = [&] {
    s.x = x0;
    s.P = P0;
    s.tau0 = tau_0;
  };
  struct Outcome {
    PcsState st;
    IekfState s;
    double cost = std::numeric_limits<double>::infinity();
  };
  auto keep = [&](const PcsState& st) { return Outcome{st, s, s.cost}; };
  Outcome continued, direct;
  Eigen::VectorXd xs = x0, ts = tau_0;
  for (int k = 1; k < k_max; ++k) {
    SensorReadings target;  // positions only: a coil axis enters with the real measurement
    target.positions = h0 + (static_cast<double>(k) / k_max) * gap;
    try {
      update(target, &xs, &ts);
      xs = s.x;
      ts = s.tau0;
    } catch (const ConvergenceError&) {
      break;  // continue from the last target reached
    }
    prior();
  }
  prior();
  s.points.clear();
  try {
    continued = keep(update(measured, &xs, &ts));
  } catch (const ConvergenceError&) {
  }
  // The direct solve from the state start() left, the tracker's warm starts included.
  prior();
  s.points.clear();
  s.last = ReducedLinearisation{};
  try {
    evaluate(x0, tau_0);
  } catch (const ConvergenceError&) {  // it converged for h0 above
  }
  try {
    direct = keep(update(measured, nullptr, nullptr));
  } catch (const ConvergenceError&) {
    if (!std::isfinite(continued.cost)) throw;
  }
  if (!(continued.cost <= direct.cost)) return direct.st;  // the tracker is at it
  const double cost = s.cost;                              // the last update's, as it was
  s = continued.s;
  s.cost = cost;
  try {  // the tracker's warm starts back at the chosen point
    evaluate(s.x, s.tau0);
  } catch (const ConvergenceError&) {
  }
  return continued.st;
}
#endif

}  // namespace ctrforce
