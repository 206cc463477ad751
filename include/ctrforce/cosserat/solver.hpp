// ctrforce — solving the Cosserat shooting problem: Newton (Broyden, trust radius) from a warm
// start or a load-moment guess, then load continuation if that fails (both from the solver
// kit); and the CosseratSolver facade that owns a model and one workspace.
#pragma once

#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "ctrforce/cosserat/shooting.hpp"
#include "ctrforce/errors.hpp"
#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/newton.hpp"

namespace ctrforce {

namespace detail {

inline std::string describe(const Loads& loads) {
  std::ostringstream os;
  os.precision(6);
  os << loads.point_forces.size() << " point force(s)";
  for (const auto& f : loads.point_forces) os << " [s=" << f.s << " f=" << format_vector(f.force_world) << "]";
  os << ", " << loads.distributed_forces.size() << " distributed force(s)";
  return os.str();
}

/// Marks a workspace busy for one solve; a second concurrent user gets an InputError instead
/// of corrupting the SUNDIALS state.
class WorkspaceLock {
 public:
  explicit WorkspaceLock(CosseratWorkspace& ws) : ws_(ws) {
    if (ws_.in_use.exchange(true))
      throw InputError(
          "CosseratSolver: used from two threads at once; give each thread its own solver "
          "(or its own CosseratWorkspace)");
  }
  ~WorkspaceLock() { ws_.in_use = false; }
  WorkspaceLock(const WorkspaceLock&) = delete;
  WorkspaceLock& operator=(const WorkspaceLock&) = delete;

 private:
  CosseratWorkspace& ws_;
};

}  // namespace detail

/// Solve with an explicit workspace (one per thread). `initial_unknowns` null: cold start (the
/// loads' base moment on the unloaded backbone); else a warm start from those unknowns (zero
/// included), reusing the workspace's Jacobian when options.reuse_jacobian. Reports failure in
/// the result; bounded work (max_iterations per Newton attempt, max_continuation_steps).
inline CosseratResult try_solve(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q,
                                const Loads& loads, const Eigen::VectorXd* initial_unknowns) {
  q.validate(model.robot());
  loads.validate(q.robot_length());
  const int nu = model.unknown_count();
  if (initial_unknowns && (initial_unknowns->size() != nu || !initial_unknowns->allFinite()))
    throw InputError("Cosserat warm start: expected " + std::to_string(nu) + " finite unknowns, got " +
                     std::to_string(initial_unknowns->size()));
  detail::WorkspaceLock lock(ws);
  detail::Shooting shoot(model, ws);
  const CosseratOptions& opt = model.options();
  solver::NewtonOptions newton;
  newton.residual_tolerance = opt.residual_tolerance;
  newton.max_iterations = opt.max_iterations;
  newton.broyden = true;
  // Trust radius: the scaled unknowns are curvatures (1/m). A step beyond one full turn over
  // the robot's length (or the current size) gives coiled trial shapes whose integration alone
  // costs more than the whole solve.
  newton.max_step = 2.0 * kPi / q.robot_length();
  newton.max_step_relative = 1.0;
  auto residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r) { return shoot.integrate(x, r, nullptr); };
  auto jacobian = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
    return shoot.integrate(x, r, &J);
  };
  int iterations = 0, jacobians = 0;
  std::string failure = "no failure";
  auto run_newton = [&](Eigen::VectorXd& x, bool reuse) {
    const solver::NewtonSummary s = solver::newton_solve(residual, jacobian, x, newton, &ws.jacobian, reuse);
    iterations += s.iterations;
    jacobians += s.jacobian_evaluations;
    if (!s.converged()) failure = s.message;
    return s.converged();
  };

  const bool warm = initial_unknowns != nullptr;
  Eigen::VectorXd x = warm ? model.to_scaled(*initial_unknowns)
                           : (loads.empty() ? Eigen::VectorXd::Zero(nu) : shoot.load_moment_guess(q, loads));
  shoot.prepare(q, loads, 1.0);
  bool ok = run_newton(x, warm && opt.reuse_jacobian);
  int steps = 0;
  if (!ok && opt.continuation && !loads.empty()) {
    // Load continuation: the unloaded solution, then the load factor raised adaptively.
    Eigen::VectorXd xc = Eigen::VectorXd::Zero(nu);
    shoot.prepare(q, loads, 0.0);
    if (run_newton(xc, false)) {
      solver::ContinuationOptions co;
      co.max_steps = opt.max_continuation_steps;
      const solver::ContinuationSummary cs = solver::continuation(
          [&](double lambda, Eigen::VectorXd& xl) {
            shoot.prepare(q, loads, lambda);
            return run_newton(xl, false);
          },
          xc, co);
      steps = cs.steps;
      ok = cs.converged;
      if (ok)
        x = xc;
      else
        failure = cs.message + "; last Newton: " + failure;
    }
  }

  CosseratResult result;
  // The last integration usually was at the final unknowns and full load: reuse its samples.
  if (!(ws.capture_valid_ && ws.prepared_scale_ == 1.0 && ws.last_x_.size() == x.size() && ws.last_x_ == x)) {
    shoot.prepare(q, loads, 1.0);
    Eigen::VectorXd r(nu);
    ws.last_residual_ = shoot.integrate(x, r, nullptr) ? solver::norm_of(r, solver::Norm::Infinity)
                                                       : std::numeric_limits<double>::infinity();
  }
  result.residual = ws.last_residual_;
  if (ws.capture_valid_) shoot.fill_result(result);
  result.iterations = iterations;
  result.jacobian_evaluations = jacobians;
  result.continuation_steps = steps;
  result.unknowns = model.from_scaled(x);
  result.converged_ = ok && result.residual <= 10.0 * opt.residual_tolerance;
  if (result.converged_) {
    result.message = "converged";
  } else {
    std::ostringstream os;
    os.precision(3);
    os << "Cosserat shooting did not converge: residual " << result.residual << " 1/m after " << iterations
       << " Newton iterations and " << steps << " continuation steps (" << failure
       << "); alpha = " << detail::format_vector(q.alpha) << ", beta = " << detail::format_vector(q.beta) << ", "
       << detail::describe(loads);
    result.message = os.str();
    ws.jacobian.valid = false;
  }
  return result;
}

/// Exact loaded-CTR solver for one robot: an immutable CosseratModel and one workspace. Use one
/// instance per thread (a concurrent second caller gets an InputError).
class CosseratSolver {
 public:
  explicit CosseratSolver(Robot robot, CosseratOptions options = {})
      : model_(std::make_shared<const CosseratModel>(std::move(robot), options)),
        ws_(std::make_unique<CosseratWorkspace>(*model_)) {}

  const CosseratModel& model() const { return *model_; }
  const Robot& robot() const { return model_->robot(); }
  const CosseratOptions& options() const { return model_->options(); }
  int unknown_count() const { return model_->unknown_count(); }

  /// Cold solve (the loads' base moment on the unloaded backbone as the guess). Throws
  /// InputError on bad input and ConvergenceError (residual, configuration) if no equilibrium
  /// is found after Newton and, if enabled, load continuation.
  CosseratResult solve(const Actuation& q, const Loads& loads) { return checked(try_solve(q, loads)); }
  /// Warm solve from `initial_unknowns` (e.g. the previous result's `unknowns`; zero is a
  /// genuine warm start: the straight, untwisted guess).
  CosseratResult solve(const Actuation& q, const Loads& loads, const Eigen::VectorXd& initial_unknowns) {
    return checked(try_solve(q, loads, initial_unknowns));
  }
  /// Like solve() but reports failure in the result (converged() == false) instead of throwing.
  CosseratResult try_solve(const Actuation& q, const Loads& loads) {
    return ctrforce::try_solve(*model_, *ws_, q, loads, nullptr);
  }
  CosseratResult try_solve(const Actuation& q, const Loads& loads, const Eigen::VectorXd& initial_unknowns) {
    return ctrforce::try_solve(*model_, *ws_, q, loads, &initial_unknowns);
  }

  /// Scaled shooting residual (1/m) at physical unknowns: [(R^T m)_xy(beta_1) / E_1 I_1,
  /// G_i J_i u_iz(beta_i) / E_1 I_1].
  Eigen::VectorXd shooting_residual(const Actuation& q, const Loads& loads, const Eigen::VectorXd& unknowns) {
    q.validate(model_->robot());
    loads.validate(q.robot_length());
    if (unknowns.size() != unknown_count())
      throw InputError("shooting_residual: expected " + std::to_string(unknown_count()) + " unknowns, got " +
                       std::to_string(unknowns.size()));
    detail::WorkspaceLock lock(*ws_);
    detail::Shooting shoot(*model_, *ws_);
    shoot.prepare(q, loads, 1.0);
    Eigen::VectorXd r(unknown_count());
    if (!shoot.integrate(model_->to_scaled(unknowns), r, nullptr))
      r.setConstant(std::numeric_limits<double>::quiet_NaN());
    return r;
  }

 private:
  static CosseratResult checked(CosseratResult r) {
    if (!r.converged()) throw ConvergenceError(r.message, r.residual, r.iterations);
    return r;
  }

  std::shared_ptr<const CosseratModel> model_;
  std::unique_ptr<CosseratWorkspace> ws_;
};

}  // namespace ctrforce
