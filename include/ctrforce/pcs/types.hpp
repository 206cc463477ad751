// ctrforce — PCS options, one evaluation's state and the eq. 15 Jacobians (plain values).
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/errors.hpp"

namespace ctrforce {

struct PcsOptions {
  /// Pieces per section (h). Default from the convergence study in BENCHMARKS.md.
  int pieces_per_section = 5;
  /// Force-point fixed point (Fig. 3): stop when positions move less than this (m).
  double fixed_point_tolerance = 1e-9;
  int max_fixed_point_iterations = 200;
  /// Torsion solve (distal torsions = 0): Newton tolerance (1/m) and iteration limit.
  double torsion_tolerance = 1e-9;
  int max_torsion_iterations = 30;
  /// Maximum spacing of returned backbone samples (m); corners are always included.
  double output_spacing = 1e-3;
  /// Evaluate each piece's constant strain at its midpoint (second order in the piece length)
  /// instead of at its proximal corner as in the paper's eq. 4-6 (first order).
  bool midpoint = true;

  void validate(const std::string& source = "PcsOptions") const {
    auto fail = [&](const std::string& f, double v, const char* rule) {
      std::ostringstream os;
      os << source << ": " << f << " = " << v << " " << rule;
      throw InputError(os.str());
    };
    if (pieces_per_section < 1) fail("pieces_per_section", pieces_per_section, "must be >= 1");
    if (!(fixed_point_tolerance > 0)) fail("fixed_point_tolerance", fixed_point_tolerance, "must be > 0");
    if (max_fixed_point_iterations < 1) fail("max_fixed_point_iterations", max_fixed_point_iterations, "must be >= 1");
    if (!(torsion_tolerance > 0)) fail("torsion_tolerance", torsion_tolerance, "must be > 0");
    if (max_torsion_iterations < 1) fail("max_torsion_iterations", max_torsion_iterations, "must be >= 1");
    if (!(output_spacing > 0)) fail("output_spacing", output_spacing, "must be > 0");
  }
};

/// One PCS evaluation. Corner arrays have K columns; the dense backbone (`s`, `position`,
/// `rotation`) is filled only when requested.
struct PcsState {
  Eigen::VectorXd tau_L;             ///< (n) distal torsion of each tube, 1/m (paper eq. 10)
  Eigen::Matrix3Xd force_points;     ///< (3, NF) positions of the force locations, m
  Eigen::Matrix3Xd sensor_points;    ///< (3, NS) positions of the sensor locations, m
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  int fixed_point_iterations = 0;
  double fixed_point_change = 0.0;   ///< last position update of the fixed point, m
  bool converged = false;
  Eigen::VectorXd s;                       ///< (N) dense backbone samples (if recorded), m
  Eigen::Matrix3Xd position;               ///< (3, N) base frame, m
  std::vector<Eigen::Matrix3d> rotation;   ///< N x R_base_bishop
};

/// Total derivatives of paper eq. 15 at (q, F, tau0), through the P fixed point:
/// tau_L (n) and the sensor positions Y (3 NS) w.r.t. F (3 NF, stacked by force), tau0 (n) and
/// q (2n). Names follow the paper (J_tauF = d chi/dF + Gamma d xi/dF, ...).
struct PcsJacobians {
  Eigen::MatrixXd J_tauF, J_tautau, J_tauq;
  Eigen::MatrixXd J_PF, J_Ptau, J_Pq;   ///< sensor positions Y
  Eigen::MatrixXd Gamma;                ///< d chi/dP (I - d xi/dP)^{-1}, (n, 3 NF)
  /// (I - d xi/dP)^{-1}, (3 NF, 3 NF): a chord for the P fixed point near this point.
  Eigen::MatrixXd fixed_point_inverse;
  /// Total derivatives of the force-point positions P (3 NF) w.r.t. F, tau0 and q: predict P.
  Eigen::MatrixXd J_forcepoints_F, J_forcepoints_tau, J_forcepoints_q;
};

}  // namespace ctrforce
