// ctrforce — the one estimator driver: an Estimator stepped through a stream of samples (a log
// read row by row, a TrackerLog, a simulation) by an EstimatorSession, and what it estimated,
// as arrays (a Trajectory). `ctrforce estimate`, the demo, Estimator.run in Python, the
// tracking benchmark, the report and the study all run through run_estimator.
#pragma once

#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/session.hpp"

namespace ctrforce {

/// What a run keeps and checks.
struct RunOptions {
  std::string source = "<samples>";  ///< the log's name in errors and warnings
  PlausibilityOptions plausibility;
  bool record = true;     ///< keep the per-sample arrays (false: a stream, only counted)
  long shapes_from = -1;  ///< keep the estimated backbone of every row from this one on (0: all, -1: none)
};

/// The estimates of a run, one row per sample (N rows; none when RunOptions::record is false).
struct Trajectory {
  long samples = 0;                     ///< samples processed
  bool error_bars = false;              ///< the method reports covariances (iekf)
  Eigen::VectorXd t;                    ///< (N) s
  Eigen::MatrixXd forces;               ///< (N, 3 NF) F_1x, F_1y, F_1z, F_2x, ..; base frame, N
  Eigen::MatrixXd force_std;            ///< (N, 3 NF) 1-sigma, N (zeros without error bars)
  Eigen::MatrixXd resultant_force_std;  ///< (N, 3) 1-sigma of the sum of the forces, N
  Eigen::MatrixXd locations;            ///< (N, NF) arc length of each located force, m ((N, 0): fixed)
  Eigen::MatrixXd location_std;         ///< (N, NF) its 1-sigma, m ((N, 0): fixed)
  /// A line load (Estimate::line; empty otherwise): its centroid and 1-sigma (N, m), the
  /// basis nodes' arc lengths (N, K; m) and the load per length there (N, 3 K; N/m).
  Eigen::VectorXd centroid, centroid_std;
  Eigen::MatrixXd load_s, load_profile;
  Eigen::MatrixXd tau0;                    ///< (N, n) proximal torsions, 1/m
  Eigen::MatrixXd tip;                     ///< (N, 3) m
  Eigen::MatrixXd sensors;                 ///< (N, 3 NS) estimated sensor positions, m
  Eigen::VectorXd residual;                ///< (N) RMS measured - estimated sensor distance, m
  std::vector<SampleStatus> status;        ///< (N)
  Eigen::MatrixXd position_noise;          ///< (N, NS) m per coordinate (iekf; (N, 0) otherwise)
  Eigen::VectorXd omega_F;                 ///< (N) N/sqrt(s) (iekf; 0 otherwise)
  Eigen::VectorXd normalized_innovation;   ///< (N) (iekf; 0 otherwise)
  Eigen::VectorXd weakest_singular_value;  ///< (N) identifiability (0 where not computed)
  Eigen::VectorXd update_seconds;          ///< (N) wall time of each update, s
  std::vector<long> shape_rows;            ///< rows (0-based) whose backbone is kept, ascending
  std::vector<PcsState> shapes;            ///< the estimated backbones of shape_rows
  std::vector<SampleWarning> warnings;     ///< implausible measurements, in sample order

  long rows() const { return static_cast<long>(t.size()); }
  /// (N, 3) the sum of the forces, N.
  Eigen::MatrixXd resultant_force() const {
    Eigen::MatrixXd r = Eigen::MatrixXd::Zero(t.size(), 3);
    for (Eigen::Index k = 0; k < forces.cols() / 3; ++k) r += forces.middleCols(3 * k, 3);
    return r;
  }
};

/// One processed sample, as run_estimator hands it to a sink (a CSV writer, a progress line).
struct RunStep {
  const TrackerSample& sample;
  const Estimate& estimate;
  const EstimatorSession& session;  ///< its warnings() are this sample's; estimator().shape()
};

/// Fills `out` with the next sample; false at the end of the stream (or to stop early).
using SampleSource = std::function<bool(TrackerSample&)>;
using RunSink = std::function<void(const RunStep&)>;

/// Steps `estimator` through every sample of `next` (it goes on from the estimator's state:
/// reset() it for a new run). Errors name the source and line (EstimatorSession::step).
CTRFORCE_INLINE Trajectory run_estimator(Estimator& estimator, const SampleSource& next, const RunOptions& options = {},
                                         const RunSink& sink = {});

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_TRAJECTORY)
namespace detail {

// What a row keeps of an estimate besides the estimate without its covariance.
struct RowExtras {
  Eigen::VectorXd force_std;  // (3 NF)
  Eigen::Vector3d resultant_std;
  double seconds = 0;
};

// The estimates in rows of arrays.
CTRFORCE_INLINE void fill_trajectory(Trajectory& out, const std::vector<Estimate>& e, const std::vector<RowExtras>& x) {
  const auto n = static_cast<Eigen::Index>(e.size());
  if (n == 0) return;
  const Eigen::Index nf = e[0].forces.cols(), ns = e[0].sensors.cols(), nt = e[0].tau0.size();
  const Eigen::Index nn = e[0].position_noise.size(), nl = e[0].locations.size(), nk = e[0].line.node_s.size();
  out.centroid.resize(nk ? n : 0), out.centroid_std.resize(nk ? n : 0);
  out.load_s.resize(n, nk), out.load_profile.resize(n, 3 * nk);
  out.locations.resize(n, nl), out.location_std.resize(n, e[0].location_std.size() == nl ? nl : 0);
  out.t.resize(n), out.residual.resize(n), out.omega_F.resize(n), out.normalized_innovation.resize(n);
  out.weakest_singular_value.resize(n), out.update_seconds.resize(n);
  out.forces.resize(n, 3 * nf), out.force_std.resize(n, 3 * nf), out.resultant_force_std.resize(n, 3);
  out.tau0.resize(n, nt), out.tip.resize(n, 3), out.sensors.resize(n, 3 * ns), out.position_noise.resize(n, nn);
  out.status.resize(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const Estimate& s = e[static_cast<std::size_t>(i)];
    out.t(i) = s.t, out.residual(i) = s.residual, out.omega_F(i) = s.omega_F;
    out.normalized_innovation(i) = s.normalized_innovation, out.weakest_singular_value(i) = s.weakest_singular_value;
    const RowExtras& xi = x[static_cast<std::size_t>(i)];
    out.update_seconds(i) = xi.seconds;
    out.forces.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.forces.data(), 3 * nf);
    out.force_std.row(i) = xi.force_std.transpose();
    out.resultant_force_std.row(i) = xi.resultant_std.transpose();
    out.tau0.row(i) = s.tau0.transpose();
    out.tip.row(i) = s.tip.transpose();
    out.sensors.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.sensors.data(), 3 * ns);
    if (nn > 0) out.position_noise.row(i) = s.position_noise.transpose();
    if (nl > 0) out.locations.row(i) = s.locations.transpose();
    if (out.location_std.cols() > 0) out.location_std.row(i) = s.location_std.transpose();
    if (nk > 0) {
      out.centroid(i) = s.line.centroid, out.centroid_std(i) = s.line.centroid_std;
      out.load_s.row(i) = s.line.node_s.transpose();
      out.load_profile.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.line.profile.data(), 3 * nk);
    }
    out.status[static_cast<std::size_t>(i)] = s.status;
  }
}

}  // namespace detail

CTRFORCE_INLINE Trajectory run_estimator(Estimator& estimator, const SampleSource& next, const RunOptions& options,
                                         const RunSink& sink) {
  EstimatorSession session(estimator, options.source, options.plausibility);
  Trajectory out;
  out.error_bars = estimator.method() == EstimatorMethod::Iekf;
  std::vector<Estimate> kept;  // without their covariances (a run may be long)
  std::vector<detail::RowExtras> extras;
  TrackerSample sample;
  while (next(sample)) {
    const auto t0 = std::chrono::steady_clock::now();
    const Estimate& e = session.step(sample);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const long row = out.samples++;
    if (sink) sink(RunStep{sample, e, session});
    for (const SampleWarning& w : session.warnings()) out.warnings.push_back(w);
    if (options.shapes_from >= 0 && row >= options.shapes_from) {
      out.shape_rows.push_back(row);
      out.shapes.push_back(estimator.shape());
    }
    if (!options.record) continue;
    const Eigen::Matrix3Xd sd = e.force_std();
    extras.push_back({Eigen::Map<const Eigen::VectorXd>(sd.data(), sd.size()), e.resultant_force_std(), dt});
    kept.push_back(e);
    kept.back().force_covariance.resize(0, 0);
    kept.back().weakest_direction.resize(0);
  }
  detail::fill_trajectory(out, kept, extras);
  return out;
}
#endif

}  // namespace ctrforce
