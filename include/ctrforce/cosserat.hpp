// ctrforce — exact Cosserat-rod model of an externally loaded CTR (Rucker, Jones & Webster,
// IEEE T-RO 26(5) 2010), integrated with SUNDIALS (ARKODE explicit RK or CVODE Adams) and
// solved by shooting.
//
// Formulation. The reference frame R(s) is a Bishop (rotation-minimising) frame of the shared
// backbone: R' = R [u_B]x with u_B = [u_x, u_y, 0]. Tube i's material frame is R Rz(theta_i),
// so its torsion is u_iz = theta_i'. With K_i = diag(E_i I_i, E_i I_i, G_i J_i),
// u*_i = [0, kappa_i, 0] (DESIGN §1) and the internal force n(s) known in closed form from the
// loads (no shape dependence, the loads are in the world frame), the equations are
//   p'       = R e3
//   R'       = R [u_B]x,   u_B,xy = (R^T m + sum_i E_i I_i Rz(theta_i) u*_i)_xy / sum_i E_i I_i
//   m'       = -p' x n(s)                                   (Rucker 2010 eq. 5, no moments)
//   theta_i' = u_iz
//   u_iz'    = (E_i I_i / G_i J_i) kappa_i u_ix,  u_ix = (Rz(theta_i)^T u_B)_x   (eq. 12)
// with p(0) = 0, R(0) = I, theta_i(0) = alpha_i + (L_i - beta_i) u_iz(0) (paper eq. 7: the
// transmission behind the base only twists), (R^T m)_z(0) = sum_i G_i J_i u_iz(0), and the
// boundary conditions u_iz(beta_i) = 0 (free tube ends) and m(beta_1) = 0 (no tip moment).
// Shooting unknowns: (R^T m)_xy(0) and u_iz(0), i = 1..n.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include "ctrforce/errors.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/sundials_vector.hpp"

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

namespace detail {

/// Index map of the ODE state of one backbone copy (no magic offsets in the math).
struct CosseratLayout {
  int n = 0;
  static constexpr int p = 0, R = 3, m = 12, theta = 15;
  int uz() const { return theta + n; }
  int size() const { return theta + 2 * n; }
};

/// Per-section constants used by the right-hand side.
struct SectionData {
  int tube_count = 0;
  Eigen::VectorXd kappa;       // precurvature per tube, 1/m
  double sum_EI = 0.0;
  Eigen::Vector3d n_mid = Eigen::Vector3d::Zero();  // internal force at the section midpoint
  Eigen::Vector3d w = Eigen::Vector3d::Zero();      // distributed force per length on the section
  double s_mid = 0.0;
};

struct RhsData {
  CosseratLayout layout;
  int copies = 1;
  const SectionData* section = nullptr;
  Eigen::VectorXd EI, EI_over_GJ;
};

/// Right-hand side of one copy: reads like Rucker 2010 (see the file header).
inline void rod_rhs(const RhsData& d, double s, const double* y, double* dy) {
  const CosseratLayout& L = d.layout;
  const SectionData& sec = *d.section;
  Eigen::Map<const Eigen::Matrix3d> R(y + L.R);
  Eigen::Map<const Eigen::Vector3d> m(y + L.m);
  const double* theta = y + L.theta;
  const double* uz = y + L.uz();

  const Eigen::Vector3d mB = R.transpose() * m;
  double ux = mB.x(), uy = mB.y();
  for (int i = 0; i < sec.tube_count; ++i) {
    const double k = d.EI(i) * sec.kappa(i);
    ux -= k * std::sin(theta[i]);
    uy += k * std::cos(theta[i]);
  }
  ux /= sec.sum_EI;
  uy /= sec.sum_EI;

  const Eigen::Vector3d n = sec.n_mid + (sec.s_mid - s) * sec.w;
  const Eigen::Vector3d e3 = R.col(2);
  Eigen::Map<Eigen::Vector3d>(dy + L.p) = e3;
  Eigen::Map<Eigen::Matrix3d> dR(dy + L.R);
  dR.col(0) = -uy * e3;
  dR.col(1) = ux * e3;
  dR.col(2) = uy * R.col(0) - ux * R.col(1);
  Eigen::Map<Eigen::Vector3d>(dy + L.m) = -e3.cross(n);
  for (int i = 0; i < L.n; ++i) {
    if (i < sec.tube_count) {
      dy[L.theta + i] = uz[i];
      const double uix = std::cos(theta[i]) * ux + std::sin(theta[i]) * uy;
      dy[L.uz() + i] = d.EI_over_GJ(i) * sec.kappa(i) * uix;
    } else {
      dy[L.theta + i] = 0.0;
      dy[L.uz() + i] = 0.0;
    }
  }
}

inline int sundials_rhs(sunrealtype s, N_Vector y, N_Vector ydot, void* user) {
  const auto& d = *static_cast<const RhsData*>(user);
  const double* yy = N_VGetArrayPointer(y);
  double* dd = N_VGetArrayPointer(ydot);
  const int dim = d.layout.size();
  for (int c = 0; c < d.copies; ++c) rod_rhs(d, s, yy + c * dim, dd + c * dim);
  return 0;
}

inline void sundials_silent(int, const char*, const char*, char*, void*) {}

/// One ODE integrator over a fixed state size: restart at a section boundary, then advance
/// (or interpolate) to output points inside the section.
class OdeIntegrator {
 public:
  virtual ~OdeIntegrator() = default;
  OdeIntegrator(const OdeIntegrator&) = delete;  // owns SUNDIALS memory
  OdeIntegrator& operator=(const OdeIntegrator&) = delete;
  double* state() { return N_VGetArrayPointer(y_); }
  int size() const { return size_; }
  /// Restart at s0 from the current state, integrating no further than s_stop. `record`:
  /// outputs will be interpolated inside the section (the step is capped at max_step).
  virtual bool restart(double s0, double s_stop, bool record) = 0;
  /// Advance (or interpolate) to s_out; false on integrator failure.
  virtual bool advance(double s_out) = 0;
  /// Call at s = 0 of every integration.
  virtual void begin() {}

 protected:
  OdeIntegrator(int size, const CosseratOptions& opt, const Eigen::VectorXd& abstol)
      : size_(size), max_step_(opt.max_step) {
    if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("SUNContext_Create failed");
    y_ = nvec::make(size, ctx_);
    atol_ = nvec::make(size, ctx_);
    if (!y_ || !atol_) throw std::runtime_error("N_Vector allocation failed");
    N_VConst(0.0, y_);
    for (int i = 0; i < size; ++i) NV_Ith_S(atol_, i) = abstol(i % abstol.size());
  }
  void release() {
    if (y_) N_VDestroy(y_);
    if (atol_) N_VDestroy(atol_);
    if (ctx_) SUNContext_Free(&ctx_);
    y_ = atol_ = nullptr;
  }
  static void check(int flag, const char* what) {
    if (flag != 0) throw std::runtime_error(std::string("SUNDIALS setup failed in ") + what);
  }
  int size_ = 0;
  double max_step_ = 0.0;  // step cap while recording (CosseratOptions::max_step)
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  N_Vector atol_ = nullptr;
};

/// ARKODE explicit Runge-Kutta (Dormand-Prince 5(4), FSAL). Restarting it at a transition point
/// costs nothing beyond the step it takes: the previous section's step size is the first guess.
class ErkIntegrator final : public OdeIntegrator {
 public:
  ErkIntegrator(int size, RhsData* data, const CosseratOptions& opt, const Eigen::VectorXd& abstol)
      : OdeIntegrator(size, opt, abstol) {
    mem_ = ERKStepCreate(sundials_rhs, 0.0, y_, ctx_);
    if (!mem_) throw std::runtime_error("ARKODE allocation failed");
    check(ERKStepSVtolerances(mem_, opt.relative_tolerance, atol_), "ERKStepSVtolerances");
    check(ERKStepSetTableNum(mem_, ARKODE_DORMAND_PRINCE_7_4_5), "ERKStepSetTableNum");
    // Cubic Hermite from the step's end values and slopes: exact FSAL data, no extra RHS calls.
    check(ERKStepSetInterpolantDegree(mem_, 3), "ERKStepSetInterpolantDegree");
    check(ERKStepSetUserData(mem_, data), "ERKStepSetUserData");
    check(ERKStepSetMaxNumSteps(mem_, opt.max_ode_steps), "ERKStepSetMaxNumSteps");
    check(ERKStepSetErrHandlerFn(mem_, sundials_silent, nullptr), "ERKStepSetErrHandlerFn");
  }
  ~ErkIntegrator() override {
    if (mem_) ERKStepFree(&mem_);
    release();
  }
  bool restart(double s0, double s_stop, bool record) override {
    // The step the controller would take next carries over to the next section; the first
    // section starts from what the previous integration's first section ended with.
    double h = 0.0;
    if (section_ > 0 && ERKStepGetCurrentStep(mem_, &h) != ARK_SUCCESS) h = 0.0;
    if (section_ == 1) first_step_ = h;
    if (section_ == 0) h = first_step_;
    ++section_;
    if (ERKStepReset(mem_, s0, y_) != ARK_SUCCESS) return false;
    const double cap = record ? max_step_ : 0.0;  // 0: no limit
    double h0 = std::min(h, s_stop - s0);
    if (cap > 0.0) h0 = std::min(h0, cap);
    return ERKStepSetMaxStep(mem_, cap) == ARK_SUCCESS && ERKStepSetInitStep(mem_, h0) == ARK_SUCCESS &&
           ERKStepSetStopTime(mem_, s_stop) == ARK_SUCCESS;
  }
  void begin() override { section_ = 0; }
  bool advance(double s_out) override {
    sunrealtype t = 0;
    return ERKStepEvolve(mem_, s_out, y_, &t, ARK_NORMAL) >= 0;
  }

 private:
  void* mem_ = nullptr;
  int section_ = 0;
  double first_step_ = 0.0;  // 0: let ARKODE estimate
};

/// CVODE Adams-Moulton + fixed-point iteration (the rod ODE is not stiff).
class AdamsIntegrator final : public OdeIntegrator {
 public:
  AdamsIntegrator(int size, RhsData* data, const CosseratOptions& opt, const Eigen::VectorXd& abstol)
      : OdeIntegrator(size, opt, abstol) {
    mem_ = CVodeCreate(CV_ADAMS, ctx_);
    if (!mem_) throw std::runtime_error("CVODE allocation failed");
    check(CVodeInit(mem_, sundials_rhs, 0.0, y_), "CVodeInit");
    check(CVodeSVtolerances(mem_, opt.relative_tolerance, atol_), "CVodeSVtolerances");
    nls_ = SUNNonlinSol_FixedPoint(y_, 0, ctx_);
    check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
    check(CVodeSetUserData(mem_, data), "CVodeSetUserData");
    check(CVodeSetMaxNumSteps(mem_, opt.max_ode_steps), "CVodeSetMaxNumSteps");
    check(CVodeSetErrHandlerFn(mem_, sundials_silent, nullptr), "CVodeSetErrHandlerFn");
  }
  ~AdamsIntegrator() override {
    if (mem_) CVodeFree(&mem_);
    if (nls_) SUNNonlinSolFree(nls_);
    release();
  }
  bool restart(double s0, double s_stop, bool record) override {
    return CVodeReInit(mem_, s0, y_) == CV_SUCCESS && CVodeSetMaxStep(mem_, record ? max_step_ : 0.0) == CV_SUCCESS &&
           CVodeSetStopTime(mem_, s_stop) == CV_SUCCESS;
  }
  bool advance(double s_out) override {
    sunrealtype t = 0;
    return CVode(mem_, s_out, y_, &t, CV_NORMAL) >= 0;
  }

 private:
  void* mem_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
};

inline std::unique_ptr<OdeIntegrator> make_integrator(int size, RhsData* data, const CosseratOptions& opt,
                                                      const Eigen::VectorXd& abstol) {
  if (opt.integrator == CosseratIntegrator::Adams) return std::make_unique<AdamsIntegrator>(size, data, opt, abstol);
  return std::make_unique<ErkIntegrator>(size, data, opt, abstol);
}

}  // namespace detail

/// Exact loaded-CTR solver for one robot. Holds its SUNDIALS workspaces: one instance per thread.
class CosseratSolver {
 public:
  explicit CosseratSolver(Robot robot, CosseratOptions options = {})
      : robot_(std::move(robot)), options_(options) {
    robot_.validate();
    options_.validate();
    const int n = robot_.tube_count();
    layout_.n = n;
    data_.layout = layout_;
    data_.EI.resize(n);
    data_.EI_over_GJ.resize(n);
    for (int i = 0; i < n; ++i) {
      data_.EI(i) = robot_.tubes[i].bending_stiffness();
      data_.EI_over_GJ(i) = data_.EI(i) / robot_.tubes[i].torsional_stiffness();
    }
    moment_scale_ = data_.EI.sum();
    tip_moment_scale_ = data_.EI(0);
    Eigen::VectorXd abstol = Eigen::VectorXd::Constant(layout_.size(), options_.absolute_tolerance);
    abstol.segment<3>(layout_.m).setConstant(options_.absolute_tolerance * moment_scale_);
    for (int i = 0; i < n; ++i)  // torsion error weighted by its moment, like the residual
      abstol(layout_.uz() + i) = options_.absolute_tolerance * tip_moment_scale_ / robot_.tubes[i].torsional_stiffness();
    single_ = detail::make_integrator(layout_.size(), &data_, options_, abstol);
    stacked_ = detail::make_integrator(layout_.size() * (unknown_count() + 1), &data_, options_, abstol);
  }

  const Robot& robot() const { return robot_; }
  const CosseratOptions& options() const { return options_; }
  int unknown_count() const { return robot_.tube_count() + 2; }

  /// Solve from a zero guess (straight, untwisted start). Throws ConvergenceError.
  CosseratResult solve(const Actuation& q, const Loads& loads) {
    return solve(q, loads, Eigen::VectorXd::Zero(unknown_count()));
  }

  /// Solve from `initial_unknowns` (e.g. the previous result's `unknowns`). Throws InputError on
  /// bad input and ConvergenceError (with the residual and configuration) if no equilibrium is
  /// found after Newton and, if enabled, load continuation.
  CosseratResult solve(const Actuation& q, const Loads& loads, const Eigen::VectorXd& initial_unknowns) {
    CosseratResult r = try_solve(q, loads, initial_unknowns);
    if (!r.converged()) throw ConvergenceError(r.message, r.residual, r.iterations);
    return r;
  }

  /// Like solve() but reports failure in the result (converged() == false) instead of throwing.
  /// Bounded work: at most max_iterations Newton steps per attempt and max_continuation_steps
  /// load steps, so configurations near snapping return (unconverged) instead of hanging.
  CosseratResult try_solve(const Actuation& q, const Loads& loads, const Eigen::VectorXd& initial_unknowns) {
    q.validate(robot_);
    loads.validate(q.robot_length());
    if (initial_unknowns.size() != unknown_count() || !initial_unknowns.allFinite())
      throw InputError("Cosserat warm start: expected " + std::to_string(unknown_count()) +
                       " finite unknowns, got " + std::to_string(initial_unknowns.size()));
    const bool warm = initial_unknowns.squaredNorm() > 0.0;
    Stats stats;
    Eigen::VectorXd x = warm || loads.empty() ? to_scaled(initial_unknowns) : load_moment_guess(q, loads);
    prepare(q, loads, 1.0);
    bool ok = newton(x, warm && options_.reuse_jacobian && jacobian_valid_, stats);
    int steps = 0;
    if (!ok && options_.continuation && !loads.empty()) ok = continuation(q, loads, x, stats, steps);

    CosseratResult result;
    // The last integration usually was at the final unknowns and full load: reuse its samples.
    if (!(capture_valid_ && prepared_scale_ == 1.0 && last_x_.size() == x.size() && last_x_ == x)) {
      prepare(q, loads, 1.0);
      Eigen::VectorXd r(unknown_count());
      Eigen::MatrixXd* none = nullptr;
      last_residual_ = integrate(x, r, none) ? norm(r) : std::numeric_limits<double>::infinity();
    }
    result.residual = last_residual_;
    if (capture_valid_) fill_result(result);
    result.iterations = stats.iterations;
    result.jacobian_evaluations = stats.jacobians;
    result.continuation_steps = steps;
    result.unknowns = from_scaled(x);
    result.converged_ = ok && result.residual <= 10.0 * options_.residual_tolerance;
    if (result.converged_) {
      result.message = "converged";
    } else {
      std::ostringstream os;
      os.precision(3);
      os << "Cosserat shooting did not converge: residual " << result.residual << " 1/m after "
         << stats.iterations << " Newton iterations and " << steps
         << " continuation steps (" << stats.last_failure << "); alpha = " << detail::format_vector(q.alpha)
         << ", beta = " << detail::format_vector(q.beta) << ", " << describe(loads);
      result.message = os.str();
      jacobian_valid_ = false;
    }
    return result;
  }

  /// Scaled shooting residual (1/m) at physical unknowns: [(R^T m)_xy(beta_1) / E_1 I_1,
  /// G_i J_i u_iz(beta_i) / E_1 I_1].
  Eigen::VectorXd shooting_residual(const Actuation& q, const Loads& loads, const Eigen::VectorXd& unknowns) {
    q.validate(robot_);
    loads.validate(q.robot_length());
    prepare(q, loads, 1.0);
    Eigen::VectorXd r(unknown_count());
    Eigen::MatrixXd* no_jac = nullptr;
    if (!integrate(to_scaled(unknowns), r, no_jac)) r.setConstant(std::numeric_limits<double>::quiet_NaN());
    return r;
  }

 private:
  struct Stats {
    int iterations = 0;
    int jacobians = 0;
    std::string last_failure = "no failure";
  };

  static std::string describe(const Loads& loads) {
    std::ostringstream os;
    os.precision(6);
    os << loads.point_forces.size() << " point force(s)";
    for (const auto& f : loads.point_forces) os << " [s=" << f.s << " f=" << detail::format_vector(f.force_world) << "]";
    os << ", " << loads.distributed_forces.size() << " distributed force(s)";
    return os.str();
  }

  // Scaled unknowns are moments in curvature units: bending (R^T m)_xy(0) / sum EI and
  // torsional G_i J_i u_iz(0) / sum EI. Posing torsion as a moment keeps the shooting Jacobian
  // well conditioned even when G_i J_i >> E_i I_i (torsionally rigid tubes).
  Eigen::VectorXd to_scaled(const Eigen::VectorXd& u) const {
    Eigen::VectorXd x = u;
    x.head<2>() /= moment_scale_;
    for (int i = 0; i < layout_.n; ++i) x(2 + i) *= robot_.tubes[i].torsional_stiffness() / moment_scale_;
    return x;
  }
  Eigen::VectorXd from_scaled(const Eigen::VectorXd& x) const {
    Eigen::VectorXd u = x;
    u.head<2>() *= moment_scale_;
    for (int i = 0; i < layout_.n; ++i) u(2 + i) *= moment_scale_ / robot_.tubes[i].torsional_stiffness();
    return u;
  }

  /// Sections and their constant data for this actuation and load.
  void prepare(const Actuation& q, const Loads& loads_unscaled, double scale) {
    const Loads loads = loads_unscaled.scaled(scale);
    prepared_scale_ = scale;
    capture_valid_ = false;
    q_ = q;
    const auto sections = segment(robot_, q, loads.breakpoints());
    sections_.clear();
    sections_geom_ = sections;
    for (const auto& sec : sections) {
      detail::SectionData d;
      d.tube_count = sec.tube_count;
      d.kappa = sec.precurvature;
      d.sum_EI = data_.EI.head(sec.tube_count).sum();
      d.s_mid = 0.5 * (sec.s_begin + sec.s_end);
      d.n_mid = loads.internal_force(d.s_mid);
      for (const auto& df : loads.distributed_forces)
        if (df.s_begin <= d.s_mid && d.s_mid <= df.s_end) d.w += df.force_per_length_world;
      sections_.push_back(d);
    }
  }

  void initial_state(const Eigen::VectorXd& x, double* y) const {
    const int n = layout_.n;
    std::fill(y, y + layout_.size(), 0.0);
    Eigen::Map<Eigen::Matrix3d>(y + layout_.R).setIdentity();
    const Eigen::VectorXd uz = from_scaled(x).tail(n);
    double mz = 0.0;
    for (int i = 0; i < n; ++i) {
      const double GJ = robot_.tubes[i].torsional_stiffness();
      mz += GJ * uz(i);
      y[layout_.theta + i] = q_.alpha(i) + (robot_.tubes[i].length() - q_.beta(i)) * uz(i);  // eq. 7
      y[layout_.uz() + i] = uz(i);
    }
    y[layout_.m + 0] = x(0) * moment_scale_;
    y[layout_.m + 1] = x(1) * moment_scale_;
    y[layout_.m + 2] = mz;
  }

  /// Scaled boundary residual of one copy's state at s = end of the backbone, using the
  /// end torsions captured when each tube ended.
  void boundary_residual(const double* y_tip, const Eigen::VectorXd& uz_end, Eigen::Ref<Eigen::VectorXd> r) const {
    Eigen::Map<const Eigen::Matrix3d> R(y_tip + layout_.R);
    Eigen::Map<const Eigen::Vector3d> m(y_tip + layout_.m);
    const Eigen::Vector3d mB = R.transpose() * m;
    r(0) = mB.x() / tip_moment_scale_;
    r(1) = mB.y() / tip_moment_scale_;
    for (int i = 0; i < layout_.n; ++i) r(2 + i) = robot_.tubes[i].torsional_stiffness() * uz_end(i) / tip_moment_scale_;
  }

  /// Cold start under load: the base moment the loads exert on the unloaded, untwisted backbone
  /// (m(0) = sum p_k x f_k + int p x w ds, one plain integration) instead of zero. Splits its
  /// axial part over the tubes in proportion to G_i J_i. Falls back to zero on ODE failure.
  Eigen::VectorXd load_moment_guess(const Actuation& q, const Loads& loads) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(unknown_count());
    prepare(q, loads, 0.0);
    Eigen::VectorXd r;
    if (!integrate(x, r, nullptr)) return x;
    const int dim = layout_.size();
    auto position = [&](double s) {  // linear between samples; loads sit on samples anyway
      const auto it = std::lower_bound(rec_s_.begin(), rec_s_.end(), s);
      const std::size_t k = std::min<std::size_t>(it - rec_s_.begin(), rec_s_.size() - 1);
      Eigen::Map<const Eigen::Vector3d> pk(rec_y_.data() + k * dim + layout_.p);
      if (k == 0 || rec_s_[k] - s <= 0.0) return Eigen::Vector3d(pk);
      Eigen::Map<const Eigen::Vector3d> pj(rec_y_.data() + (k - 1) * dim + layout_.p);
      const double t = (s - rec_s_[k - 1]) / (rec_s_[k] - rec_s_[k - 1]);
      return Eigen::Vector3d((1 - t) * pj + t * pk);
    };
    Eigen::Vector3d m0 = Eigen::Vector3d::Zero();
    for (const auto& f : loads.point_forces) m0 += position(f.s).cross(f.force_world);
    for (const auto& d : loads.distributed_forces)
      for (std::size_t k = 1; k < rec_s_.size(); ++k) {
        const double a = std::max(rec_s_[k - 1], d.s_begin), b = std::min(rec_s_[k], d.s_end);
        if (b > a) m0 += (b - a) * (0.5 * (position(a) + position(b))).cross(d.force_per_length_world);
      }
    Eigen::VectorXd u = Eigen::VectorXd::Zero(unknown_count());
    u.head<2>() = m0.head<2>();  // R(0) = I: base-frame and Bishop-frame components coincide
    double GJ = 0.0;
    for (int i = 0; i < layout_.n; ++i) GJ += robot_.tubes[i].torsional_stiffness();
    for (int i = 0; i < layout_.n; ++i) u(2 + i) = m0.z() / GJ;
    x = to_scaled(u);
    return x.allFinite() ? x : Eigen::VectorXd::Zero(unknown_count());
  }

  /// Integrate from s = 0 to beta_1. With `J` non-null, integrates the nominal copy and one
  /// perturbed copy per unknown in one system (internal numerical differentiation: all copies
  /// share the step sequence, so the difference quotients are smooth and accurate). Without `J`,
  /// records samples (at transition points and at most output_spacing apart) so that the last
  /// plain evaluation doubles as the output. False on ODE failure.
  bool integrate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    capture_valid_ = false;
    const int dim = layout_.size();
    const int nu = unknown_count();
    const int copies = J ? nu + 1 : 1;
    const bool record = J == nullptr;
    detail::OdeIntegrator& ode = J ? *stacked_ : *single_;
    data_.copies = copies;
    Eigen::VectorXd delta(nu);
    double* y = ode.state();
    initial_state(x, y);
    for (int j = 0; j < copies - 1; ++j) {
      delta(j) = 1e-7 * std::max(1.0, std::abs(x(j)));
      Eigen::VectorXd xp = x;
      xp(j) += delta(j);
      initial_state(xp, y + (j + 1) * dim);
    }
    Eigen::MatrixXd uz_end(layout_.n, copies);
    uz_end.setConstant(std::numeric_limits<double>::quiet_NaN());
    rec_s_.clear();
    rec_y_.clear();
    auto capture = [&](double s) {
      if (!record) return;
      rec_s_.push_back(s);
      rec_y_.insert(rec_y_.end(), y, y + dim);
    };
    capture(0.0);
    ode.begin();
    const double beta1 = q_.beta(0);
    for (std::size_t k = 0; k < sections_.size(); ++k) {
      const Section& g = sections_geom_[k];
      data_.section = &sections_[k];
      const double len = g.length();
      if (len < 1e-9) {
        // Too short for the integrator: one explicit Euler step is exact to O(len^2).
        Eigen::VectorXd dy(ode.size());
        for (int c = 0; c < copies; ++c) detail::rod_rhs(data_, g.s_begin, y + c * dim, dy.data() + c * dim);
        for (int i = 0; i < ode.size(); ++i) y[i] += len * dy(i);
      } else {
        if (!ode.restart(g.s_begin, g.s_end, record)) return false;
        const int pieces = record ? std::max(1, static_cast<int>(std::ceil(len / options_.output_spacing - 1e-9))) : 1;
        for (int p = 1; p <= pieces; ++p) {
          const double s_out = p == pieces ? g.s_end : g.s_begin + len * p / pieces;
          if (!ode.advance(s_out)) return false;
          if (p < pieces) capture(s_out);
        }
      }
      for (int c = 0; c < copies; ++c) {
        const double* yc = y + c * dim;
        if (!Eigen::Map<const Eigen::VectorXd>(yc, dim).allFinite()) return false;
        for (int i = 0; i < layout_.n; ++i)
          if (std::abs(q_.beta(i) - g.s_end) <= 1e-12 * std::max(1.0, beta1)) uz_end(i, c) = yc[layout_.uz() + i];
      }
      capture(g.s_end);
    }
    for (int i = 0; i < layout_.n; ++i)
      for (int c = 0; c < copies; ++c)
        if (std::isnan(uz_end(i, c))) uz_end(i, c) = y[c * dim + layout_.uz() + i];  // beta_i == beta_1 merged
    r.resize(nu);
    boundary_residual(y, uz_end.col(0), r);
    if (J) {
      J->resize(nu, nu);
      Eigen::VectorXd rp(nu);
      for (int j = 0; j < nu; ++j) {
        boundary_residual(y + (j + 1) * dim, uz_end.col(j + 1), rp);
        J->col(j) = (rp - r) / delta(j);
      }
    }
    last_x_ = x;
    capture_valid_ = record && r.allFinite();
    last_residual_ = norm(r);
    return r.allFinite();
  }

  void fill_result(CosseratResult& out) const {
    const std::vector<double>& s = rec_s_;
    const int N = static_cast<int>(s.size());
    const int n = layout_.n;
    out.s.resize(N);
    out.position.resize(3, N);
    out.rotation.resize(N);
    out.torsion.resize(n, N);
    out.twist.resize(n, N);
    out.moment_world.resize(3, N);
    out.force_world.resize(3, N);
    const double tol = 1e-12 * std::max(1.0, q_.beta(0));
    for (int k = 0; k < N; ++k) {
      Eigen::Map<const Eigen::VectorXd> y(rec_y_.data() + k * layout_.size(), layout_.size());
      out.s(k) = s[k];
      out.position.col(k) = y.segment<3>(layout_.p);
      out.rotation[k] = Eigen::Map<const Eigen::Matrix3d>(y.data() + layout_.R);
      out.moment_world.col(k) = y.segment<3>(layout_.m);
      out.force_world.col(k) = loads_force_at(s[k]);
      for (int i = 0; i < n; ++i) {
        const bool present = s[k] <= q_.beta(i) + tol;
        out.torsion(i, k) = present ? y(layout_.uz() + i) : std::numeric_limits<double>::quiet_NaN();
        out.twist(i, k) = present ? y(layout_.theta + i) : std::numeric_limits<double>::quiet_NaN();
      }
    }
  }

  Eigen::Vector3d loads_force_at(double s) const {
    // Sections hold the force in closed form; pick the section containing s (the proximal one
    // at a boundary, i.e. the value just before a distal point force).
    for (std::size_t k = 0; k < sections_.size(); ++k)
      if (s <= sections_geom_[k].s_end || k + 1 == sections_.size())
        return sections_[k].n_mid + (sections_[k].s_mid - s) * sections_[k].w;
    return Eigen::Vector3d::Zero();
  }

  double norm(const Eigen::VectorXd& r) const { return r.allFinite() ? r.lpNorm<Eigen::Infinity>() : std::numeric_limits<double>::infinity(); }

  /// Quasi-Newton (Broyden) with Armijo backtracking on the scaled unknowns: one stacked
  /// integration gives a Jacobian, then each iteration costs one plain integration (a fifth of
  /// a stacked one for three tubes) with Broyden's update, and the Jacobian is recomputed
  /// whenever progress stalls. `reuse`: start from the cached Jacobian (warm starts).
  bool newton(Eigen::VectorXd& x, bool reuse, Stats& st) {
    const int nu = unknown_count();
    Eigen::VectorXd r(nu), rn_vec(nu);
    Eigen::MatrixXd* none = nullptr;
    auto fail = [&](std::string why) {
      st.last_failure = std::move(why);
      return false;
    };
    bool fresh = !(reuse && integrate(x, r, none));  // warm: residual only, cached Jacobian
    if (fresh) {
      ++st.jacobians;
      if (!integrate(x, r, &J_)) return fail("ODE failed at the initial guess");
    }
    jacobian_valid_ = true;
    double rn = norm(r);
    for (int it = 0; it < options_.max_iterations; ++it) {
      if (rn <= options_.residual_tolerance) return true;
      ++st.iterations;
      Eigen::FullPivLU<Eigen::MatrixXd> lu(J_);
      if (!J_.allFinite() || lu.rank() < nu) {
        if (fresh) return fail("rank-deficient shooting Jacobian");
        ++st.jacobians;
        if (!integrate(x, r, &J_)) return fail("ODE failed");
        fresh = true;
        rn = norm(r);
        continue;
      }
      Eigen::VectorXd dx = -lu.solve(r);
      // Trust region: the scaled unknowns are curvatures (1/m). A step beyond one full turn over
      // the robot's length (or the current size) leads to coiled trial shapes whose
      // integration alone costs more than the whole solve; shorten it and let Newton continue.
      const double radius = std::max(2.0 * kPi / q_.beta(0), x.lpNorm<Eigen::Infinity>());
      const double step_size = dx.lpNorm<Eigen::Infinity>();
      if (step_size > radius) dx *= radius / step_size;
      double t = 1.0, rn_new = std::numeric_limits<double>::infinity();
      bool accepted = false;
      Eigen::VectorXd xn;
      for (int ls = 0; ls < 12 && !accepted; ++ls, t *= 0.5) {
        xn = x + t * dx;
        if (integrate(xn, rn_vec, none)) rn_new = norm(rn_vec);
        accepted = rn_new <= (1.0 - 1e-4 * t) * rn;
        if (accepted) break;
      }
      if (!accepted) {
        if (fresh) {
          std::ostringstream os;
          os.precision(3);
          os << "line search stalled at residual " << rn;
          return fail(os.str());
        }
        ++st.jacobians;  // stale Jacobian: refresh it and retry from the same point
        if (!integrate(x, r, &J_)) return fail("ODE failed");
        fresh = true;
        rn = norm(r);
        continue;
      }
      const Eigen::VectorXd sx = xn - x, yr = rn_vec - r;
      const double previous = rn;
      x = xn;
      r = rn_vec;
      rn = rn_new;
      if (rn <= options_.residual_tolerance) {
        return true;
      } else if (t < 1.0 || rn > 0.1 * previous) {
        ++st.jacobians;  // slow progress: a fresh Jacobian here
        if (!integrate(x, r, &J_)) return fail("ODE failed");
        fresh = true;
        rn = norm(r);
      } else {
        J_ += (yr - J_ * sx) * sx.transpose() / sx.squaredNorm();  // Broyden's good update
        fresh = false;
      }
    }
    if (rn <= options_.residual_tolerance) return true;
    std::ostringstream os;
    os.precision(3);
    os << "iteration limit " << options_.max_iterations << " reached at residual " << rn;
    return fail(os.str());
  }

  /// Load continuation: solve unloaded, then raise the load factor with adaptive steps, each
  /// started from a secant prediction through the last two equilibria.
  bool continuation(const Actuation& q, const Loads& loads, Eigen::VectorXd& x, Stats& st, int& steps) {
    Eigen::VectorXd xc = Eigen::VectorXd::Zero(unknown_count());
    prepare(q, loads, 0.0);
    if (!newton(xc, false, st)) return false;
    Eigen::VectorXd x_prev = xc;
    double lambda = 0.0, lambda_prev = 0.0, step = 0.25;
    while (steps < options_.max_continuation_steps) {
      ++steps;
      const double target = std::min(1.0, lambda + step);
      Eigen::VectorXd xt = xc;
      if (lambda > lambda_prev) xt += (target - lambda) / (lambda - lambda_prev) * (xc - x_prev);
      prepare(q, loads, target);
      if (newton(xt, false, st)) {
        x_prev = xc;
        lambda_prev = lambda;
        xc = xt;
        lambda = target;
        if (lambda >= 1.0) {
          x = xc;
          return true;
        }
        step *= 1.5;
      } else {
        step *= 0.5;
        if (step < 1e-4) {
          st.last_failure = "continuation step fell below 1e-4 of the load at load factor " +
                            std::to_string(lambda) + " (a limit point or snap?)";
          return false;
        }
      }
    }
    st.last_failure = "continuation step limit reached at load factor " + std::to_string(lambda);
    return false;
  }

  Robot robot_;
  CosseratOptions options_;
  detail::CosseratLayout layout_;
  detail::RhsData data_;
  double moment_scale_ = 1.0;
  double tip_moment_scale_ = 1.0;
  std::unique_ptr<detail::OdeIntegrator> single_, stacked_;
  Actuation q_;
  std::vector<detail::SectionData> sections_;
  std::vector<Section> sections_geom_;
  std::vector<double> rec_s_, rec_y_;  // samples of the last integration (nominal copy)
  Eigen::VectorXd last_x_;
  double last_residual_ = std::numeric_limits<double>::infinity();
  bool capture_valid_ = false;
  double prepared_scale_ = 1.0;
  Eigen::MatrixXd J_;
  bool jacobian_valid_ = false;
};

}  // namespace ctrforce
