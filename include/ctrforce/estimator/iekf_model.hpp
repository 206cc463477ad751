// ctrforce — the PCS model as the iekf uses it along a stream: evaluations at a fixed-point
// tolerance far below the tracker noise, numbered linearisations with the torsion solve
// eliminated (estimator/reduced_linearisation.hpp), and fresh fixed-point chords.
#pragma once

#include <algorithm>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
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

  IekfModel(const ObserverOptions& options, int forces, int tubes)
      : nf_(forces), n_(tubes), start_noise_(options.position_noise_or_start()) {}

  /// The fixed point's tolerance (m): far below the tracker noise, not at machine precision
  /// (sweeps are the cost).
  double fixed_point_tolerance(const PcsTracker& tracker) const {
    return std::max(tracker.model().options().fixed_point_tolerance, kFixedPointFraction * start_noise_);
  }

  /// The model at forces x (the first 3 NF entries) and torsions tau.
  PcsState evaluate(PcsTracker& tracker, const SampleId& where, const Actuation& q, const Eigen::VectorXd& x,
                    const Eigen::VectorXd& tau, int max_sweeps = -1) const {
    return tracker.evaluate(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_), tau, where,
                            fixed_point_tolerance(tracker), max_sweeps);
  }

  /// Fresh tangents at the evaluation `st` of (x, tau), with a new id; `count` (the sample's
  /// linearisations) goes up by one.
  ReducedLinearisation linearise(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                 const Eigen::VectorXd& tau, const PcsState& st, const WhitenedResidual& residual,
                                 int& count);

  /// A fresh fixed-point chord when the last evaluation needed many iterations.
  static void refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                            const Eigen::VectorXd& tau, const PcsState& st);

 private:
  int nf_ = 0, n_ = 0;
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
  const pcs::Tangents t =
      tracker.model().tangents(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_), tau, st.force_points);
  const int f = 3 * nf_;
  tracker.set_prediction(t.force_points.leftCols(f), t.force_points.middleCols(f, n_));
  ReducedLinearisation lin = ReducedLinearisation::from(t, st, residual, nf_);
  lin.id = id;
  return lin;
}

CTRFORCE_INLINE void IekfModel::refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                                              const Eigen::VectorXd& tau, const PcsState& st) {
  if (tracker.has_chord() && tracker.last_iterations() <= kChordIterations) return;
  const int nf = static_cast<int>(st.force_points.cols());
  const Eigen::MatrixXd chord =
      tracker.model().fixed_point_chord(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf), tau, st.force_points);
  if (chord.size() && chord.allFinite()) tracker.set_chord(chord);
}
#endif

}  // namespace ctrforce
