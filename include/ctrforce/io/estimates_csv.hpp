// ctrforce — the estimates CSV: t, fx_k, fy_k, fz_k..., [sfx_k, sfy_k, sfz_k...], [s_k, ss_k...],
// tip_x, tip_y, tip_z, residual, status[, nis, weakest_sv, weakest_force, weakest_dx,
// weakest_dy, weakest_dz, noise_1.., omega_F].
// The bracketed columns are written by methods with error bars (iekf); s_k, ss_k (m) where the
// forces are located (ObserverOptions::locate_forces).
#pragma once

#include <algorithm>
#include <cmath>
#include <ostream>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/io/csv_columns.hpp"

namespace ctrforce {

namespace detail {
/// The force location (0-based) carrying the largest share of a direction in force space.
CTRFORCE_INLINE int dominant_force(const Eigen::VectorXd& v);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ESTIMATES_CSV)
CTRFORCE_INLINE int dominant_force(const Eigen::VectorXd& v) {
  int best = 0;
  double share = -1.0;
  for (Eigen::Index k = 0; k + 2 < v.size(); k += 3)
    if (v.segment<3>(k).squaredNorm() > share) {
      share = v.segment<3>(k).squaredNorm();
      best = static_cast<int>(k / 3);
    }
  return best;
}
#endif
}  // namespace detail

/// `sensors`: with `uncertainty`, the noise_k columns of the tracker noise per sensor.
/// `located`: the forces' arc lengths s_k and their 1-sigma ss_k. `line`: the forces are a
/// line load's coefficients; its resultant Fx, Fy, Fz (sFx, sFy, sFz) and centroid s_c (ss_c)
/// are written instead (Estimate::line).
CTRFORCE_INLINE CsvColumns<Estimate> estimate_columns(int forces, bool uncertainty = false, int sensors = 0,
                                                      bool located = false, bool line = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ESTIMATES_CSV)
CTRFORCE_INLINE CsvColumns<Estimate> estimate_columns(int forces, bool uncertainty, int sensors, bool located,
                                                      bool line) {
  CsvColumns<Estimate> c;
  c.add("t", [](const Estimate& e) { return e.t; });
  if (line) {
    c.add_xyz("F", "", [](const Estimate& e, int a) { return e.line.resultant(a); });
    if (uncertainty) c.add_xyz("sF", "", [](const Estimate& e, int a) { return e.line.resultant_std(a); });
    c.add("s_c", [](const Estimate& e) { return e.line.centroid; });
    if (uncertainty) c.add("ss_c", [](const Estimate& e) { return e.line.centroid_std; });
  }
  for (int k = 0; k < forces && !line; ++k)
    c.add_xyz("f", "_" + std::to_string(k + 1), [k](const Estimate& e, int a) { return e.forces(a, k); });
  if (uncertainty)
    for (int k = 0; k < forces && !line; ++k)
      c.add_xyz("sf", "_" + std::to_string(k + 1), [k](const Estimate& e, int a) { return e.force_std(k, a); });
  if (located)
    for (int k = 0; k < forces; ++k) {
      c.add("s_" + std::to_string(k + 1),
            [k](const Estimate& e) { return k < e.locations.size() ? e.locations(k) : 0.0; });
      c.add("ss_" + std::to_string(k + 1),
            [k](const Estimate& e) { return k < e.location_std.size() ? e.location_std(k) : 0.0; });
    }
  c.add_xyz("tip_", "", [](const Estimate& e, int a) { return e.tip(a); });
  c.add("residual", [](const Estimate& e) { return e.residual; });
  c.add_text("status", [](const Estimate& e) { return status_name(e.status); });
  if (uncertainty) {
    c.add("nis", [](const Estimate& e) { return e.normalized_innovation; });
    c.add("weakest_sv", [](const Estimate& e) { return e.weakest_singular_value; });
    // The forces' part of the direction (located forces: the arc lengths' entries follow).
    auto force_part = [forces](const Estimate& e) {
      return Eigen::VectorXd(e.weakest_direction.head(std::min<Eigen::Index>(e.weakest_direction.size(), 3 * forces)));
    };
    c.add("weakest_force", [force_part](const Estimate& e) { return detail::dominant_force(force_part(e)) + 1.0; });
    c.add_xyz("weakest_d", "", [force_part](const Estimate& e, int a) {
      const int k = detail::dominant_force(force_part(e));
      if (e.weakest_direction.size() < 3 * k + 3) return 0.0;
      const Eigen::Vector3d d = e.weakest_direction.segment<3>(3 * k);
      return d.norm() > 0 ? d(a) / d.norm() : 0.0;
    });
    for (int k = 0; k < sensors; ++k)
      c.add("noise_" + std::to_string(k + 1),
            [k](const Estimate& e) { return k < e.position_noise.size() ? e.position_noise(k) : 0.0; });
    c.add("omega_F", [](const Estimate& e) { return e.omega_F; });
  }
  return c;
}
#endif

CTRFORCE_INLINE void write_estimates_header(std::ostream& os, int forces, bool uncertainty = false, int sensors = 0,
                                            bool located = false, bool line = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ESTIMATES_CSV)
CTRFORCE_INLINE void write_estimates_header(std::ostream& os, int forces, bool uncertainty, int sensors, bool located,
                                            bool line) {
  estimate_columns(forces, uncertainty, sensors, located, line).write_header(os);
}
#endif

/// One row; builds the schema each call: in a loop, build estimate_columns() once.
CTRFORCE_INLINE void write_estimate_row(std::ostream& os, const Estimate& e);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ESTIMATES_CSV)
CTRFORCE_INLINE void write_estimate_row(std::ostream& os, const Estimate& e) {
  estimate_columns(static_cast<int>(e.forces.cols()), e.force_covariance.size() > 0,
                   static_cast<int>(e.position_noise.size()), e.locations.size() > 0, !e.line.empty())
      .write_row(os, e, 12);
}
#endif

}  // namespace ctrforce
