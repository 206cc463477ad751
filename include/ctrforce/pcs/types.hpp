// ctrforce — PCS options, one evaluation's state and the eq. 15 Jacobians (plain values).
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/schema/options.hpp"

namespace ctrforce {

struct PcsOptions {
  /// Pieces per section (h). Default from the convergence study in BENCHMARKS.md.
  int pieces_per_section = 5;
  /// Force-point fixed point (Fig. 3): stop when positions move less than this (m).
  double fixed_point_tolerance = 1e-9;
  /// Sweeps (a Newton step of the fallback counts four) before an evaluation gives up. A cap,
  /// not a cost: most evaluations take 2-10. At 200 the Newton fallback of the hard ones (the
  /// Table 1 robot under a hung weight) was left a few steps, and kpcs, whose eq. 15 Jacobians
  /// difference through the fixed point, lost half its accuracy (BENCHMARKS.md, issue 25).
  int max_fixed_point_iterations = 2000;
  /// Torsion solve (distal torsions = 0): Newton tolerance (1/m) and iteration limit.
  double torsion_tolerance = 1e-9;
  int max_torsion_iterations = 30;
  /// Maximum spacing of returned backbone samples (m); corners are always included.
  double output_spacing = 1e-3;
  /// Evaluate each piece's constant strain at its midpoint (second order in the piece length)
  /// instead of at its proximal corner as in the paper's eq. 4-6 (first order).
  bool midpoint = true;

  static const std::vector<schema::Field<PcsOptions>>& fields();
  void validate(const std::string& source = "PcsOptions") const { schema::validate_fields(*this, fields(), source); }
};

/// One PCS evaluation. Corner arrays have K columns; the dense backbone (`s`, `position`,
/// `rotation`) is filled only when requested.
struct PcsState {
  Eigen::VectorXd tau_L;            ///< (n) distal torsion of each tube, 1/m (paper eq. 10)
  Eigen::Matrix3Xd force_points;    ///< (3, NF) positions of the force locations, m
  Eigen::Matrix3Xd force_tangents;  ///< (3, NF) unit backbone tangent at each force location
  Eigen::Matrix3Xd sensor_points;   ///< (3, NS) positions of the sensor locations, m
  /// (3, 3 NS) backbone (Bishop) frame at each sensor: columns 3k..3k+2 are R_base_bishop at
  /// sensor k (the third column is the unit tangent).
  Eigen::Matrix3Xd sensor_frames;
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  int fixed_point_iterations = 0;   ///< sweeps the Fig. 3 fixed point took (a Newton Jacobian counts 3)
  double fixed_point_change = 0.0;  ///< last position update of the fixed point, m
  bool converged = false;
  Eigen::VectorXd s;                      ///< (N) dense backbone samples (if recorded), m
  Eigen::Matrix3Xd position;              ///< (3, N) base frame, m
  std::vector<Eigen::Matrix3d> rotation;  ///< N x R_base_bishop
};

/// Total derivatives of paper eq. 15 at (q, F, tau0), through the P fixed point:
/// tau_L (n) and the sensor positions Y (3 NS) w.r.t. F (3 NF, stacked by force), tau0 (n) and
/// q (2n). Names follow the paper (J_tauF = d chi/dF + Gamma d xi/dF, ...).
struct PcsJacobians {
  Eigen::MatrixXd J_tauF, J_tautau, J_tauq;
  Eigen::MatrixXd J_PF, J_Ptau, J_Pq;  ///< sensor positions Y
  Eigen::MatrixXd Gamma;               ///< d chi/dP (I - d xi/dP)^{-1}, (n, 3 NF)
  /// (I - d xi/dP)^{-1}, (3 NF, 3 NF): a chord for the P fixed point near this point.
  Eigen::MatrixXd fixed_point_inverse;
  /// Total derivatives of the force-point positions P (3 NF) w.r.t. F, tau0 and q: predict P.
  Eigen::MatrixXd J_forcepoints_F, J_forcepoints_tau, J_forcepoints_q;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_TYPES)
CTRFORCE_INLINE const std::vector<schema::Field<PcsOptions>>& PcsOptions::fields() {
  using O = PcsOptions;
  using schema::Bound;
  static const std::vector<schema::Field<O>> table = {
      {"pieces_per_section", &O::pieces_per_section, Bound::at_least(1).up_to(10000), "", "PCS pieces per section (h)"},
      {"fixed_point_tolerance", &O::fixed_point_tolerance, Bound::positive().up_to(1e-2), "m",
       "force-point fixed point (Fig. 3): position change to stop at"},
      {"max_fixed_point_iterations", &O::max_fixed_point_iterations, Bound::at_least(1).up_to(1e6), "",
       "fixed point iteration limit"},
      {"torsion_tolerance", &O::torsion_tolerance, Bound::positive().up_to(1.0), "1/m",
       "torsion solve: distal torsion to stop at"},
      {"max_torsion_iterations", &O::max_torsion_iterations, Bound::at_least(1).up_to(1e6), "",
       "torsion solve iteration limit"},
      {"output_spacing", &O::output_spacing, Bound::closed(1e-6, 1.0), "m",
       "largest spacing of the returned backbone samples"},
      {"midpoint",
       &O::midpoint,
       {},
       "",
       "strain at each piece's midpoint (2nd order) instead of its proximal corner (paper)"},
  };
  return table;
}
#endif

}  // namespace ctrforce
