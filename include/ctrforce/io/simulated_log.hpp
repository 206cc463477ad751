// ctrforce — the simulated log: the tracker-log columns plus ground truth (true_fx..z is the
// resultant of all loads, true_tip_x..z, true_x_k..true_z_k the noise-free sensors, the
// stability margin of the truth, snaps and the energy they released in J).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "ctrforce/core/config.hpp"
#include "ctrforce/io/csv_columns.hpp"
#include "ctrforce/io/tracker_log.hpp"
#include "ctrforce/simulation/scenario.hpp"

namespace ctrforce {

/// `orientations`: qw_k..qz_k after the positions (scenarios with orientations = true).
CTRFORCE_INLINE CsvColumns<SimulatedSample> simulated_columns(int tubes, int sensors, bool orientations = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SIMULATED_LOG)
CTRFORCE_INLINE CsvColumns<SimulatedSample> simulated_columns(int tubes, int sensors, bool orientations) {
  using S = SimulatedSample;
  CsvColumns<S> c;
  c.add("t", [](const S& s) { return s.t; });
  for (int i = 0; i < tubes; ++i) c.add("alpha_" + std::to_string(i + 1), [i](const S& s) { return s.q.alpha(i); });
  for (int i = 0; i < tubes; ++i) c.add("beta_" + std::to_string(i + 1), [i](const S& s) { return s.q.beta(i); });
  for (int k = 0; k < sensors; ++k)
    c.add_xyz("", "_" + std::to_string(k + 1), [k](const S& s, int a) { return s.measured(a, k); });
  for (int k = 0; k < sensors && orientations; ++k)
    for (int a = 0; a < 4; ++a)
      c.add(std::string(1, 'q') + "wxyz"[a] + "_" + std::to_string(k + 1),
            [k, a](const S& s) { return s.measured_orientations(a, k); });
  c.add_xyz("true_f", "", [](const S& s, int a) { return s.true_force(a); });
  c.add_xyz("true_tip_", "", [](const S& s, int a) { return s.true_tip(a); });
  for (int k = 0; k < sensors; ++k)
    c.add_xyz("true_", "_" + std::to_string(k + 1), [k](const S& s, int a) { return s.true_sensors(a, k); });
  // The truth's elastic stability (1 at the base, <= 0 unstable; NaN never: the simulator only
  // writes stable equilibria, and writes 1 when the check is off) and the snaps.
  c.add("true_stability_margin",
        [](const S& s) { return s.truth.stability.computed ? s.truth.stability.margin : 1.0; });
  c.add("true_snap", [](const S& s) { return s.snapped ? 1.0 : 0.0; });
  c.add("true_snap_energy", [](const S& s) { return s.snap_energy_released_j; });
  return c;
}
#endif

/// The header of write_simulated_row's rows: `orientations` for samples with measured
/// orientations (the scenario's `orientations = true`), which add qw_k..qz_k.
CTRFORCE_INLINE void write_simulated_header(std::ostream& os, int tubes, int sensors, bool orientations = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SIMULATED_LOG)
CTRFORCE_INLINE void write_simulated_header(std::ostream& os, int tubes, int sensors, bool orientations) {
  simulated_columns(tubes, sensors, orientations).write_header(os);
}
#endif

/// One row; builds the schema each call: in a loop, build simulated_columns() once.
CTRFORCE_INLINE void write_simulated_row(std::ostream& os, const SimulatedSample& s);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SIMULATED_LOG)
CTRFORCE_INLINE void write_simulated_row(std::ostream& os, const SimulatedSample& s) {
  simulated_columns(static_cast<int>(s.q.alpha.size()), static_cast<int>(s.measured.cols()),
                    s.measured_orientations.cols() > 0)
      .write_row(os, s, 15);
}
#endif

/// What the tracker saw of simulated samples, as a tracker log (no truth): the estimator's
/// input. `orientations`: the sensors' measured orientations, where the samples have them.
CTRFORCE_INLINE TrackerLog simulated_tracker_log(const std::vector<SimulatedSample>& samples, bool orientations = true,
                                                 const std::string& source = "<simulation>");
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SIMULATED_LOG)
CTRFORCE_INLINE TrackerLog simulated_tracker_log(const std::vector<SimulatedSample>& samples, bool orientations,
                                                 const std::string& source) {
  TrackerLog log;
  log.source = source;
  const auto n = static_cast<Eigen::Index>(samples.size());
  const Eigen::Index tubes = n ? samples[0].q.alpha.size() : 0, ns = n ? samples[0].measured.cols() : 0;
  const bool quat = orientations && n && samples[0].measured_orientations.cols() > 0;
  log.t.resize(n);
  log.q.resize(n, 2 * tubes);
  log.positions.resize(n, 3 * ns);
  log.orientations.resize(n, quat ? 4 * ns : 0);
  log.loads.resize(n, 0);
  log.extra.resize(n, 0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const SimulatedSample& s = samples[static_cast<std::size_t>(i)];
    if (s.measured.cols() != ns || s.q.alpha.size() != tubes || (quat && s.measured_orientations.cols() != ns))
      throw InputError(source + ": sample " + std::to_string(i + 1) + " has other tubes or sensors than the first");
    log.t(i) = s.t;
    log.q.row(i) << s.q.alpha.transpose(), s.q.beta.transpose();
    log.positions.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.measured.data(), 3 * ns);
    if (quat) log.orientations.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.measured_orientations.data(), 4 * ns);
  }
  return log;
}
#endif

}  // namespace ctrforce
