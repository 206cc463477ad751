// ctrforce — Cosserat options and result (plain values).
#pragma once

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/errors.hpp"

namespace ctrforce {

/// ODE method for the rod equations (both SUNDIALS). The right-hand side jumps at every
/// transition point, so the integrator restarts there: a one-step method restarts at full order
/// with the step it had, while a multistep method climbs back up from order 1 each time.
enum class CosseratIntegrator {
  RungeKutta,  ///< ARKODE ERKStep, Dormand-Prince 5(4) with cubic Hermite dense output (default)
  Adams,       ///< CVODE variable-order Adams-Moulton with fixed-point iteration
};

struct CosseratOptions {
  CosseratIntegrator integrator = CosseratIntegrator::RungeKutta;
  /// Integrator relative tolerance.
  double relative_tolerance = 1e-7;
  /// Integrator absolute tolerance on positions (m) and angles (rad); moments use it times sum E I.
  double absolute_tolerance = 1e-9;
  /// Converged when every scaled shooting residual is below this. Residuals are moments in
  /// curvature units (1/m): tip bending moment / E_1 I_1 and end torsional moments
  /// G_i J_i u_iz(beta_i) / E_1 I_1. Keep it above the integration noise (~ rtol * |u|).
  double residual_tolerance = 1e-6;
  /// Newton iterations per solve attempt (also per continuation step).
  int max_iterations = 30;
  /// Try load continuation (load steps from the unloaded solution) when Newton fails.
  bool continuation = true;
  /// Load steps (successful or halved) before giving up.
  int max_continuation_steps = 60;
  /// Maximum spacing (m) of the returned backbone samples; transition points always included.
  double output_spacing = 1e-3;
  /// Reuse the last Jacobian (Broyden updates) when warm-started: fast along paths.
  bool reuse_jacobian = true;
  /// Integrator step limit per section.
  long max_ode_steps = 50000;
  /// Largest integration step (m) while the backbone samples are recorded: it bounds the error
  /// of the dense-output interpolation between steps (~ h^4 kappa^3 / 384).
  double max_step = 0.01;

  void validate() const {
    auto check = [](bool ok, const char* field, double v, const char* rule) {
      if (!ok) {
        std::ostringstream os;
        os << "CosseratOptions: " << field << " = " << v << " " << rule;
        throw InputError(os.str());
      }
    };
    check(relative_tolerance > 0 && relative_tolerance < 1e-2, "relative_tolerance", relative_tolerance, "must be in (0, 1e-2)");
    check(absolute_tolerance > 0, "absolute_tolerance", absolute_tolerance, "must be > 0");
    check(residual_tolerance > 0, "residual_tolerance", residual_tolerance, "must be > 0");
    check(max_iterations >= 1, "max_iterations", max_iterations, "must be >= 1");
    check(max_continuation_steps >= 1, "max_continuation_steps", max_continuation_steps, "must be >= 1");
    check(output_spacing > 0 && std::isfinite(output_spacing), "output_spacing", output_spacing, "must be > 0");
    check(max_step > 0 && std::isfinite(max_step), "max_step", max_step, "must be > 0");
    check(max_ode_steps >= 100, "max_ode_steps", static_cast<double>(max_ode_steps), "must be >= 100");
  }
};

/// A solved backbone. Columns are samples along s (at every transition point and at most
/// `output_spacing` apart); n = tube count, N = sample count.
struct CosseratResult {
  bool converged_ = false;
  std::string message;
  int iterations = 0;           ///< Newton iterations, all continuation steps included
  int continuation_steps = 0;   ///< 0 if the direct solve converged
  int jacobian_evaluations = 0;
  double residual = std::numeric_limits<double>::quiet_NaN();  ///< final scaled residual, 1/m

  Eigen::VectorXd s;                       ///< (N) arc length, m
  Eigen::Matrix3Xd position;               ///< (3, N) backbone position, base frame, m
  std::vector<Eigen::Matrix3d> rotation;   ///< N x R_base_bishop (backbone Bishop frame)
  Eigen::MatrixXd torsion;                 ///< (n, N) u_iz, 1/m; NaN where tube i is absent
  Eigen::MatrixXd twist;                   ///< (n, N) theta_i: tube i material frame about the Bishop frame, rad; NaN if absent
  Eigen::Matrix3Xd moment_world;           ///< (3, N) internal moment m, N m, base frame
  Eigen::Matrix3Xd force_world;            ///< (3, N) internal force n, N, base frame
  /// Shooting unknowns at the solution: [(R^T m)_x(0), (R^T m)_y(0) in N m, u_1z(0)..u_nz(0) in
  /// 1/m]. Pass back as a warm start.
  Eigen::VectorXd unknowns;

  bool converged() const { return converged_; }
  Eigen::Vector3d tip_position() const { return position.col(position.cols() - 1); }
  /// R_base_tip: material frame of the innermost tube at the tip.
  Eigen::Matrix3d tip_rotation() const {
    const double th = twist(0, twist.cols() - 1);
    Eigen::Matrix3d Rz;
    Rz << std::cos(th), -std::sin(th), 0, std::sin(th), std::cos(th), 0, 0, 0, 1;
    return rotation.back() * Rz;
  }
};

}  // namespace ctrforce
