// ctrforce — a line load as one uniform patch at an unknown place (`--forces patch`,
// ObserverOptions::patch_load): its resultant F (N), centroid s_c and extent e (m, along the
// backbone) are the iekf's load states, x = [F (3); s_c; e]. The PCS model applies it as kPoints
// equal point forces at the midpoints of kPoints equal cells of [s_c - e/2, s_c + e/2]: located
// forces, whose arc lengths move with each step, so the analytic location columns
// (pcs/tangent.hpp) give the patch's: d/ds_c is their sum, d/de their sum weighted by each
// point's offset. It carries the prior "one compact load", which the hats of a line load
// (pcs/load_basis.hpp) do not: three sensors barely see a load near the base, and the hats'
// resultant rests on what the force prior makes of it.
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"

namespace ctrforce {

struct LoadPatch {
  static constexpr int kPoints = 4;
  /// The start, fractions of the robot's length: centred, 0.4 of it wide.
  static constexpr double kStartCentre = 0.5, kStartExtent = 0.4;
  /// The narrowest patch, a fraction of the length (its points stay apart).
  static constexpr double kMinExtent = 0.02;

  /// Point p's offset from the centre, as a fraction of the extent.
  static double offset(int p) { return (p + 0.5) / kPoints - 0.5; }

  /// The points' fractions of the length L for a patch at (s_c, e), each in [lowest, 1].
  static std::vector<double> fractions(double s_c, double e, double L, double lowest) {
    std::vector<double> out(kPoints);
    for (int p = 0; p < kPoints; ++p) out[p] = std::clamp((s_c + offset(p) * e) / L, lowest, 1.0);
    return out;
  }
  /// (3, kPoints) the equal point forces of the resultant F.
  static Eigen::Matrix3Xd point_forces(const Eigen::Vector3d& F) { return (F / kPoints).replicate(1, kPoints); }
  /// (s_c, e) on a robot of length L with its lowest point `lowest` L from the base at least.
  static void bound(double& s_c, double& e, double L, double lowest) {
    e = std::clamp(e, kMinExtent * L, (1.0 - lowest) * L);
    s_c = std::clamp(s_c, lowest * L + 0.5 * e, L - 0.5 * e);
  }
  /// Derivatives w.r.t. [point forces (3 kPoints); `rest` others; the points' arc lengths
  /// (kPoints)] (the columns of M) to derivatives w.r.t. [F (3); the others; s_c; e].
  static Eigen::MatrixXd state_columns(const Eigen::MatrixXd& M, Eigen::Index rest) {
    const Eigen::Index f = 3 * kPoints;
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(M.rows(), 5 + rest);
    for (int p = 0; p < kPoints; ++p) {
      out.leftCols(3) += M.middleCols(3 * p, 3) / kPoints;
      out.col(3 + rest) += M.col(f + rest + p);
      out.col(4 + rest) += offset(p) * M.col(f + rest + p);
    }
    out.middleCols(3, rest) = M.middleCols(f, rest);
    return out;
  }
};

}  // namespace ctrforce
