// ctrforce — Cosserat options and result (plain values).
#pragma once

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/schema/options.hpp"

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
  /// Test the elastic stability of every solution (conjugate-point test, see stability.hpp).
  bool stability_check = true;
  /// Relative tolerance of the stability pass (its sign test needs far less than the shape);
  /// relative_tolerance where that is looser.
  double stability_tolerance = 1e-4;
  /// Largest spacing (m) of the cuts s at which the stability determinant is evaluated;
  /// output_spacing where that is larger.
  double stability_spacing = 1e-2;
  /// Stable when the margin exceeds this. Below it the equilibrium is marginal: a conjugate
  /// point lies within the sampling, or a double one (two planes at once, as in a straight rod
  /// under a purely axial load) touches zero without changing the determinant's sign.
  double stability_threshold = 1e-3;
  /// Along a warm-started path, carry the last tested verdict to an equilibrium so close to it
  /// that the margin cannot have lost half its value (the rate the margin moved between the last
  /// two tests, doubled); tested at least every 17th solve, and always near zero, after a cold
  /// start or a jump to another branch. False: the pass runs on every solution.
  bool stability_reuse = true;
  /// Branch selection: when the solve lands on an unstable equilibrium, search for a stable one
  /// (twisted and perturbed starts, load continuation) and return it; if none is found the
  /// solve fails with "only unstable equilibria found". False returns what Newton found (with
  /// `stability` saying so).
  bool stable_branch = true;
  /// Starts tried by the stable-branch search (and by find_equilibria).
  int branch_starts = 16;

  static const std::vector<schema::Field<CosseratOptions>>& fields();
  void validate(const std::string& source = "CosseratOptions") const {
    schema::validate_fields(*this, fields(), source);
  }
};

/// Elastic stability of one equilibrium by the Jacobi (conjugate-point) test of the second
/// variation of its energy. The Jacobi fields that satisfy the free-end conditions at the tip
/// (no moment, free tube ends) are integrated from the tip to the base; D(s) is the
/// determinant of their configuration part at s (tangent rotation and the material twist of
/// each tube present), 1 at the tip, continued through the transmissions behind the base. A
/// zero of D at s means the part of the robot distal to s, clamped there, has a neutral mode;
/// the equilibrium is stable when D stays positive down to the actuators. The number of sign
/// changes is the number of unstable modes (Morse index).
struct CosseratStability {
  bool computed = false;                                     ///< false: stability_check off, or the solve failed
  bool stable = false;                                       ///< margin > stability_threshold
  double margin = std::numeric_limits<double>::quiet_NaN();  ///< min of D(s) (1 at the tip); <= 0: unstable
  double margin_arc_length_m =
      std::numeric_limits<double>::quiet_NaN();                        ///< s of that minimum (0: base or transmission)
  double base_determinant = std::numeric_limits<double>::quiet_NaN();  ///< D at the actuators
  int conjugate_points = 0;                                            ///< sign changes of D (unstable modes)
  bool carried = false;  ///< the verdict of the last tested equilibrium of this warm path (stability_reuse)
};

/// A solved backbone. Columns are samples along s (at every transition point and at most
/// `output_spacing` apart); n = tube count, N = sample count.
struct CosseratResult {
  bool converged_ = false;
  std::string message;
  int iterations = 0;          ///< Newton iterations, all continuation steps included
  int continuation_steps = 0;  ///< 0 if the direct solve converged
  int jacobian_evaluations = 0;
  double residual = std::numeric_limits<double>::quiet_NaN();  ///< final scaled residual, 1/m

  Eigen::VectorXd s;                      ///< (N) arc length, m
  Eigen::Matrix3Xd position;              ///< (3, N) backbone position, base frame, m
  std::vector<Eigen::Matrix3d> rotation;  ///< N x R_base_bishop (backbone Bishop frame)
  Eigen::MatrixXd torsion;                ///< (n, N) u_iz, 1/m; NaN where tube i is absent
  Eigen::MatrixXd twist;          ///< (n, N) theta_i: tube i material frame about the Bishop frame, rad; NaN if absent
  Eigen::Matrix3Xd moment_world;  ///< (3, N) internal moment m, N m, base frame
  Eigen::Matrix3Xd force_world;   ///< (3, N) internal force n, N, base frame
  /// Shooting unknowns at the solution: [(R^T m)_x(0), (R^T m)_y(0) in N m, u_1z(0)..u_nz(0) in
  /// 1/m]. Pass back as a warm start.
  Eigen::VectorXd unknowns;
  /// Total potential energy, J: elastic (bending, torsion, transmission twist) minus the work
  /// of the loads (positions measured from the base). Compares equilibria of one actuation.
  double energy = std::numeric_limits<double>::quiet_NaN();
  CosseratStability stability;

  bool converged() const { return converged_; }
  Eigen::Vector3d tip_position() const { return position.col(position.cols() - 1); }
  /// R_base_tip: material frame of the innermost tube at the tip.
  Eigen::Matrix3d tip_rotation() const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_TYPES)
CTRFORCE_INLINE Eigen::Matrix3d CosseratResult::tip_rotation() const {
  const double th = twist(0, twist.cols() - 1);
  Eigen::Matrix3d Rz;
  Rz << std::cos(th), -std::sin(th), 0, std::sin(th), std::cos(th), 0, 0, 0, 1;
  return rotation.back() * Rz;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_TYPES

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_TYPES)
CTRFORCE_INLINE const std::vector<schema::Field<CosseratOptions>>& CosseratOptions::fields() {
  using O = CosseratOptions;
  using schema::Bound;
  static const std::vector<schema::Field<O>> table = {
      {"integrator",
       schema::Choice<O>{{"runge_kutta", "adams"},
                         [](const O& o) { return static_cast<int>(o.integrator); },
                         [](O& o, int v) { o.integrator = static_cast<CosseratIntegrator>(v); }},
       {},
       "",
       "ODE method: ARKODE Dormand-Prince 5(4) or CVODE Adams-Moulton"},
      {"relative_tolerance", &O::relative_tolerance, Bound::open(0.0, 1e-2), "", "integrator relative tolerance"},
      {"absolute_tolerance", &O::absolute_tolerance, Bound::positive().up_to(1e-2), "m, rad",
       "integrator absolute tolerance (moments: times sum E I)"},
      {"residual_tolerance", &O::residual_tolerance, Bound::positive().up_to(1.0), "1/m",
       "shooting residual (moments in curvature units) to stop at"},
      {"max_iterations", &O::max_iterations, Bound::at_least(1).up_to(1e6), "",
       "Newton iterations per attempt (and continuation step)"},
      {"continuation", &O::continuation, {}, "", "load continuation when Newton fails"},
      {"max_continuation_steps", &O::max_continuation_steps, Bound::at_least(1).up_to(1e6), "",
       "load steps (successful or halved) before giving up"},
      {"output_spacing", &O::output_spacing, Bound::closed(1e-6, 1.0), "m",
       "largest spacing of the returned backbone samples"},
      {"reuse_jacobian", &O::reuse_jacobian, {}, "", "reuse the last Jacobian (Broyden) on warm starts"},
      {"max_ode_steps", &O::max_ode_steps, Bound::at_least(100).up_to(1e9), "", "integrator step limit per section"},
      {"max_step", &O::max_step, Bound::positive().up_to(1.0), "m",
       "largest integration step while samples are recorded"},
      {"stability_check", &O::stability_check, {}, "", "conjugate-point stability test of every solution"},
      {"stability_tolerance", &O::stability_tolerance, Bound::open(0.0, 1e-2), "",
       "integrator relative tolerance of the stability pass (relative_tolerance if looser)"},
      {"stability_spacing", &O::stability_spacing, Bound::closed(1e-5, 1.0), "m",
       "largest spacing of the cuts where the stability determinant is evaluated (output_spacing if larger)"},
      {"stability_threshold", &O::stability_threshold, Bound::closed(0.0, 1.0), "",
       "stable when the stability margin exceeds this"},
      {"stability_reuse",
       &O::stability_reuse,
       {},
       "",
       "carry the last tested stability verdict along a warm path where the margin cannot have moved"},
      {"stable_branch", &O::stable_branch, {}, "", "search for a stable equilibrium when the first is unstable"},
      {"branch_starts", &O::branch_starts, Bound::at_least(1).up_to(10000), "",
       "starts tried by the stable-branch search"},
  };
  return table;
}
#endif

}  // namespace ctrforce
