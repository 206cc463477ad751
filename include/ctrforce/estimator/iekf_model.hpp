// ctrforce — the PCS model as the iekf uses it along a stream: evaluations at a fixed-point
// tolerance far below the tracker noise, numbered linearisations with the torsion solve
// eliminated (estimator/reduced_linearisation.hpp), and fresh fixed-point chords. The load
// states are x = [F (3 NF); s (NF, located forces only: each force's arc length, m)].
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/load_patch.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

class IekfModel {
 public:
  /// Fixed-point sweeps above which the chord is refreshed (a good chord takes two; the Newton
  /// fallback counts at least five).
  static constexpr int kChordIterations = 2;
  /// Fixed-point tolerance as a fraction of position_noise, or where it is learned of its 1 mm
  /// start (a learned noise falls toward its floor on a noise-free log, and the sweeps with it
  /// would triple the cost of a sample; 0.1 um is far below any tracker).
  static constexpr double kFixedPointFraction = 1e-4;

  static constexpr double kMinFraction = ObserverOptions::kMinLocationFraction;

  IekfModel(const ObserverOptions& options, int forces, int tubes)
      : nf_(forces),
        n_(tubes),
        locate_(options.locate_forces || options.patch_load),
        patch_(options.patch_load),
        start_noise_(options.position_noise_or_start()) {}

  /// The load states: 3 NF forces, and NF arc lengths where the forces are located; a patch
  /// (one force): [F; s_c; e].
  int load_states() const { return patch_ ? 5 : (locate_ ? 4 : 3) * nf_; }
  bool locates() const { return locate_; }

  /// The point forces' fractions of beta_1 at the arc lengths of x, each in [kMinFraction, 1].
  std::vector<double> fractions(const Actuation& q, const Eigen::VectorXd& x) const {
    const double L = q.robot_length();
    if (patch_) return LoadPatch::fractions(x(3), x(4), L, kMinFraction);
    std::vector<double> out(static_cast<std::size_t>(nf_));
    for (int k = 0; k < nf_; ++k) out[k] = std::clamp(x(3 * nf_ + k) / L, kMinFraction, 1.0);
    return out;
  }
  /// Each located load's unit tangent (3, NF) in the evaluation `st`, and its place (a patch:
  /// its centroid's) as a fraction of the length: what the contact prior needs.
  Eigen::Matrix3Xd load_tangents(const PcsState& st) const {
    if (!patch_) return st.force_tangents;
    return st.force_tangents.rowwise().sum().normalized();
  }
  std::vector<double> load_places(const Actuation& q, const Eigen::VectorXd& x) const {
    if (patch_) return {x(3) / q.robot_length()};
    return fractions(q, x);
  }
  /// The point forces (3, model points) of x.
  Eigen::Matrix3Xd point_forces(const Eigen::VectorXd& x) const {
    if (patch_) return LoadPatch::point_forces(x.head<3>());
    return Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_);
  }
  /// x with its arc lengths in the robot's length at q.
  void bound(Eigen::VectorXd& x, const Actuation& q) const {
    if (!locate_) return;
    const double L = q.robot_length();
    if (patch_) return LoadPatch::bound(x(3), x(4), L, kMinFraction);
    for (int k = 0; k < nf_; ++k) x(3 * nf_ + k) = std::clamp(x(3 * nf_ + k), kMinFraction * L, L);
  }
  /// The tracker's forces at the arc lengths of x (located forces; nothing otherwise).
  void place(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x) const {
    if (locate_) tracker.set_force_fractions(fractions(q, x));
  }

  /// The fixed point's tolerance (m): far below the tracker noise, not at machine precision
  /// (sweeps are the cost).
  double fixed_point_tolerance(const PcsTracker& tracker) const {
    return std::max(tracker.model().options().fixed_point_tolerance, kFixedPointFraction * start_noise_);
  }

  /// The model at forces x (the first 3 NF entries) and torsions tau.
  PcsState evaluate(PcsTracker& tracker, const SampleId& where, const Actuation& q, const Eigen::VectorXd& x,
                    const Eigen::VectorXd& tau, int max_sweeps = -1) const {
    place(tracker, q, x);
    return tracker.evaluate(q, point_forces(x), tau, where, fixed_point_tolerance(tracker), max_sweeps);
  }

  /// Fresh tangents at the evaluation `st` of (x, tau), with a new id; `count` (the sample's
  /// linearisations) goes up by one.
  ReducedLinearisation linearise(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& tau, const PcsState& st, const WhitenedResidual& residual,
                                 int& count);

  /// A fresh fixed-point chord when the last evaluation needed many iterations.
  void refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x, const Eigen::VectorXd& tau,
                     const PcsState& st) const;

 private:
  int nf_ = 0, n_ = 0;
  bool locate_ = false, patch_ = false;
  double start_noise_ = 0.0;
  long made_ = 0;  // linearisations so far: their ids
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF_MODEL)
CTRFORCE_INLINE ReducedLinearisation IekfModel::linearise(PcsTracker& tracker, const Actuation& q,
                                                          const Eigen::VectorXd& x, const Eigen::VectorXd& tau,
                                                          const PcsState& st, const WhitenedResidual& residual,
                                                          int& count) {
  ++count;
  const long id = ++made_;
  place(tracker, q, x);
  pcs::Tangents t = tracker.model().tangents(q, point_forces(x), tau, st.force_points, false, locate_);
  if (patch_)  // the points' columns to the patch's [F; s_c; e]
    for (Eigen::MatrixXd* M : {&t.tau_L, &t.sensors, &t.sensor_rotations, &t.force_points})
      *M = LoadPatch::state_columns(*M, 2 * n_);
  const int f = 3 * nf_;
  tracker.set_prediction(ReducedLinearisation::load_columns(t.force_points, nf_, n_), t.force_points.middleCols(f, n_));
  ReducedLinearisation lin = ReducedLinearisation::from(t, st, residual, nf_);
  lin.id = id;
  return lin;
}

CTRFORCE_INLINE void IekfModel::refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                              const Eigen::VectorXd& tau, const PcsState& st) const {
  if (tracker.has_chord() && tracker.last_iterations() <= kChordIterations) return;
  place(tracker, q, x);
  const Eigen::MatrixXd chord = tracker.model().fixed_point_chord(q, point_forces(x), tau, st.force_points);
  if (chord.size() && chord.allFinite()) tracker.set_chord(chord);
}
#endif

}  // namespace ctrforce
