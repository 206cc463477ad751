// ctrforce — solving the Cosserat shooting problem: Newton (Broyden, trust radius) from a warm
// start or a load-moment guess, then load continuation if that fails (both from the solver
// kit); and the CosseratSolver facade that owns a model and one workspace.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/cosserat/samples.hpp"
#include "ctrforce/cosserat/shooting.hpp"
#include "ctrforce/cosserat/stability_pass.hpp"
#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/newton.hpp"

namespace ctrforce {

namespace detail {

CTRFORCE_INLINE std::string describe(const Loads& loads);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE std::string describe(const Loads& loads) {
  std::ostringstream os;
  os.precision(6);
  os << loads.point_forces.size() << " point force(s)";
  for (const auto& f : loads.point_forces) os << " [s=" << f.s << " f=" << format_vector(f.force_world) << "]";
  os << ", " << loads.distributed_forces.size() << " distributed force(s)";
  return os.str();
}
#endif

/// Marks a workspace busy for one solve; a second concurrent user gets an InputError instead
/// of corrupting the SUNDIALS state.
class WorkspaceLock {
 public:
  explicit WorkspaceLock(CosseratWorkspace& ws);
  ~WorkspaceLock() { ws_.in_use = false; }
  WorkspaceLock(const WorkspaceLock&) = delete;
  WorkspaceLock& operator=(const WorkspaceLock&) = delete;

 private:
  CosseratWorkspace& ws_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE WorkspaceLock::WorkspaceLock(CosseratWorkspace& ws) : ws_(ws) {
  if (ws_.in_use.exchange(true))
    throw InputError(
        "CosseratSolver: used from two threads at once; give each thread its own solver "
        "(or its own CosseratWorkspace)");
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SOLVER

}  // namespace detail

namespace detail {

/// One Newton solve (plus load continuation on failure) from a guess, with the workspace's
/// counters; the solver kit's pieces wired to the shooting residual.
class ShootingSolve {
 public:
  ShootingSolve(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q);

  Shooting& shooting() { return shoot_; }

  /// Newton on the prepared problem from x (in: guess; out: last point).
  bool newton(Eigen::VectorXd& x, bool reuse);

  /// Newton at (q, loads) from x; on failure, load continuation from the unloaded solution.
  bool solve(const Actuation& q, const Loads& loads, Eigen::VectorXd& x, bool reuse);

  /// Cold start under load: the base moment the loads exert on the unloaded, untwisted backbone
  /// (m(0) = sum p_k x f_k + int p x w ds, one plain integration) instead of zero. Splits its
  /// axial part over the tubes in proportion to G_i J_i. Falls back to zero on ODE failure.
  Eigen::VectorXd load_moment_guess(const Actuation& q, const Loads& loads);

  /// dx/dlambda of the load scale lambda at the unloaded solution x0 of (q, loads x 0), with
  /// its Jacobian J (of the full residual, not UnloadedShooting's): -J^{-1} dr/dlambda, the
  /// derivative from one plain pass at a small scale.
  /// Leaves (q, loads) prepared at that scale; NaN where the pass or J fails.
  Eigen::VectorXd load_tangent(const Actuation& q, const Loads& loads, const Eigen::VectorXd& x0,
                               const Eigen::MatrixXd& J);

  /// How result() tests stability: always afresh, or as a step of a warm path (the verdict
  /// carried where StabilityReuse allows) or the start of one (tested, remembered).
  enum class Pass { Fresh, PathStep, PathStart };

  /// The result at converged unknowns x (samples, energy, stability).
  CosseratResult result(const Actuation& q, const Loads& loads, const Eigen::VectorXd& x, bool ok,
                        Pass pass = Pass::Fresh);

  int iterations = 0, jacobians = 0, continuation_steps = 0;
  std::string failure = "no failure";
  static constexpr double kIntermediateResidual = 1e-3;  // 1/m, in the scaled residual
  static constexpr double kRecordBelow = 1e3;            // x residual_tolerance

 private:
  const CosseratModel& model_;
  CosseratWorkspace& ws_;
  Shooting shoot_;
  solver::NewtonOptions newton_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE ShootingSolve::ShootingSolve(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q)
    : model_(model), ws_(ws), shoot_(model, ws) {
  const CosseratOptions& opt = model.options();
  newton_.residual_tolerance = opt.residual_tolerance;
  newton_.max_iterations = opt.max_iterations;
  newton_.broyden = true;
  // Trust radius: the scaled unknowns are curvatures (1/m). A step beyond one full turn over
  // the robot's length (or the current size) gives coiled trial shapes whose integration alone
  // costs more than the whole solve.
  newton_.max_step = 2.0 * kPi / q.robot_length();
  newton_.max_step_relative = 1.0;
  // A Newton direction that needs more than three halvings, or steps that keep leaving 90 % of
  // the residual, mark a guess in a shallow minimum far from the root: load continuation from
  // the unloaded solution is cheaper than the dozen residuals per iteration the creep costs
  // (cold solves under a 0.05 N tip force: 13 -> 4 Newton iterations at the median, BENCHMARKS.md).
  newton_.max_line_search_steps = 4;
  newton_.max_stagnant_iterations = 2;
}

CTRFORCE_INLINE bool ShootingSolve::newton(Eigen::VectorXd& x, bool reuse) {
  // Record the backbone only on trial points that will likely be the answer (the last residual
  // seen within kRecordBelow of the tolerance: Newton converges superlinearly there); result()
  // records the converged point if its pass recorded nothing.
  // The first residual is recorded too when recent solves mostly converged at their first
  // residual: a recording pass costs about three plain ones, so recording first pays when that
  // happens more than 2/3 of the time (warm paths at loose tolerances; at the defaults a warm
  // solve takes one iteration and the rate stays near zero).
  // On an unloaded problem a plain pass integrates the torsion state alone, a fifth of a
  // recording pass, so recording pays only nearer convergence: also within sqrt(tol x 1/m) (a
  // Newton step from a residual r leaves about r^2 in these curvature units). At the default
  // tolerance both bounds are 1e-3.
  const double tol = model_.options().residual_tolerance;
  const double record_below = ws_.unloaded_ ? std::min(kRecordBelow * tol, std::sqrt(tol)) : kRecordBelow * tol;
  double last = std::numeric_limits<double>::infinity();
  bool first = true;
  auto residual = [&](const Eigen::VectorXd& xx, Eigen::VectorXd& r) {
    const bool full = ws_.prepared_scale_ == 1.0;
    const bool record = full && (last <= record_below || (first && ws_.first_converged_rate_ > 2.0 / 3.0));
    const bool ok = record ? shoot_.integrate(xx, r, nullptr) : shoot_.residual(xx, r);
    last = ok ? solver::norm_of(r, solver::Norm::Infinity) : last;
    if (first && full) ws_.first_converged_rate_ += 0.25 * (double(ok && last <= tol) - ws_.first_converged_rate_);
    first = false;
    return ok;
  };
  auto jacobian = [&](const Eigen::VectorXd& xx, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
    const bool ok = shoot_.integrate(xx, r, &J);
    last = ok ? solver::norm_of(r, solver::Norm::Infinity) : last;
    return ok;
  };
  // A cached Jacobian of the other formulation (UnloadedShooting or the full one) is not this residual's.
  if (ws_.jacobian_unloaded_ != ws_.unloaded_) ws_.jacobian.valid = false;
  ws_.jacobian_unloaded_ = ws_.unloaded_;
  const solver::NewtonSummary s = solver::newton_solve(residual, jacobian, x, newton_, &ws_.jacobian, reuse);
  iterations += s.iterations;
  jacobians += s.jacobian_evaluations;
  if (!s.converged()) failure = s.message;
  return s.converged();
}

CTRFORCE_INLINE bool ShootingSolve::solve(const Actuation& q, const Loads& loads, Eigen::VectorXd& x, bool reuse) {
  shoot_.prepare(q, loads, 1.0);
  if (newton(x, reuse)) return true;
  if (!model_.options().continuation || loads.empty()) return false;
  Eigen::VectorXd xc = Eigen::VectorXd::Zero(model_.unknown_count());
  // The full formulation, not UnloadedShooting's: load_tangent needs the full residual's Jacobian.
  shoot_.prepare(q, loads, 0.0, /*reduce=*/false);
  if (!newton(xc, false)) return false;
  const Eigen::VectorXd tangent = load_tangent(q, loads, xc, ws_.jacobian.J);
  solver::ContinuationOptions co;
  co.max_steps = model_.options().max_continuation_steps;
  co.initial_step = 0.5;  // with the tangent predictor the first half of the load is one step
  const solver::ContinuationSummary cs = solver::continuation(
      [&](double lambda, Eigen::VectorXd& xl) {
        shoot_.prepare(q, loads, lambda);
        // A point on the way only seeds the next prediction: a loose residual will do.
        const double tight = newton_.residual_tolerance;
        if (lambda < 1.0) newton_.residual_tolerance = std::max(tight, kIntermediateResidual);
        const bool ok = newton(xl, false);
        newton_.residual_tolerance = tight;
        return ok;
      },
      xc, co, tangent.allFinite() ? &tangent : nullptr);
  continuation_steps += cs.steps;
  if (!cs.converged) {
    failure = cs.message + "; last Newton: " + failure;
    return false;
  }
  x = xc;
  return true;
}

CTRFORCE_INLINE Eigen::VectorXd ShootingSolve::load_moment_guess(const Actuation& q, const Loads& loads) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(model_.unknown_count());
  shoot_.prepare(q, loads, 0.0);
  Eigen::VectorXd r;
  if (!shoot_.integrate(x, r, nullptr)) return x;
  const auto& rs = ws_.rec_s_;
  const RecordedSamples samples(model_, ws_);
  auto position = [&](double s) { return samples.position(s); };
  Eigen::Vector3d m0 = Eigen::Vector3d::Zero();
  for (const auto& f : loads.point_forces) m0 += position(f.s).cross(f.force_world);
  for (const auto& d : loads.distributed_forces)
    for (std::size_t k = 1; k < rs.size(); ++k) {
      const double a = std::max(rs[k - 1], d.s_begin), b = std::min(rs[k], d.s_end);
      if (b > a) m0 += (b - a) * (0.5 * (position(a) + position(b))).cross(d.force_per_length_world);
    }
  Eigen::VectorXd u = Eigen::VectorXd::Zero(model_.unknown_count());
  u.head<2>() = m0.head<2>();  // R(0) = I: base-frame and Bishop-frame components coincide
  const double GJ = model_.GJ().sum();
  for (int i = 0; i < model_.layout().n; ++i) u(2 + i) = m0.z() / GJ;
  x = model_.to_scaled(u);
  return x.allFinite() ? x : Eigen::VectorXd::Zero(model_.unknown_count());
}

CTRFORCE_INLINE Eigen::VectorXd ShootingSolve::load_tangent(const Actuation& q, const Loads& loads,
                                                            const Eigen::VectorXd& x0, const Eigen::MatrixXd& J) {
  const int nu = model_.unknown_count();
  Eigen::VectorXd t = Eigen::VectorXd::Constant(nu, std::numeric_limits<double>::quiet_NaN());
  if (J.rows() != nu || J.cols() != nu || !J.allFinite()) return t;
  const double scale = 1e-3;  // r is smooth in the load: a forward difference from r(x0, 0) = 0
  shoot_.prepare(q, loads, scale);
  Eigen::VectorXd r(nu);
  if (!shoot_.integrate(x0, r, nullptr)) return t;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(J);
  if (lu.rank() < nu) return t;
  t = -lu.solve(r / scale);
  return t;
}

CTRFORCE_INLINE CosseratResult ShootingSolve::result(const Actuation& q, const Loads& loads, const Eigen::VectorXd& x,
                                                     bool ok, Pass pass) {
  CosseratResult result;
  // The last integration usually was at the final unknowns and full load: reuse its samples.
  // (Callers leave (q, loads) at scale 1 prepared last.)
  if (!(ws_.capture_valid_ && ws_.prepared_scale_ == 1.0 && ws_.last_x_.size() == x.size() && ws_.last_x_ == x)) {
    shoot_.prepare(q, loads, 1.0);
    Eigen::VectorXd r(model_.unknown_count());
    ws_.last_residual_ = shoot_.integrate(x, r, nullptr) ? solver::norm_of(r, solver::Norm::Infinity)
                                                         : std::numeric_limits<double>::infinity();
  }
  result.residual = ws_.last_residual_;
  if (ws_.capture_valid_) RecordedSamples(model_, ws_).fill(result);
  result.iterations = iterations;
  result.jacobian_evaluations = jacobians;
  result.continuation_steps = continuation_steps;
  result.unknowns = model_.from_scaled(x);
  result.converged_ = ok && ws_.capture_valid_ && result.residual <= 10.0 * model_.options().residual_tolerance;
  if (result.converged_) {
    result.message = "converged";
    result.energy = RecordedSamples(model_, ws_).energy(loads);
    if (model_.options().stability_check) {
      StabilityReuse& memo = ws_.stability_reuse;
      const bool reuse = pass != Pass::Fresh && model_.options().stability_reuse;
      const Eigen::VectorXd z =
          reuse ? StabilityReuse::coordinates(q, loads, x, model_.moment_scale()) : Eigen::VectorXd();
      if (!(reuse && pass == Pass::PathStep && memo.carry(z, result.stability))) {
        result.stability = StabilityPass(model_, ws_).run();
        if (reuse) memo.record(z, result.stability, pass == Pass::PathStep);
      }
    }
  }
  return result;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SOLVER

CTRFORCE_INLINE std::string failure_message(const CosseratResult& r, const ShootingSolve& solve, const Actuation& q,
                                            const Loads& loads);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE std::string failure_message(const CosseratResult& r, const ShootingSolve& solve, const Actuation& q,
                                            const Loads& loads) {
  std::ostringstream os;
  os.precision(3);
  os << "Cosserat shooting did not converge: residual " << r.residual << " 1/m after " << solve.iterations
     << " Newton iterations and " << solve.continuation_steps << " continuation steps (" << solve.failure
     << "); alpha = " << format_vector(q.alpha) << ", beta = " << format_vector(q.beta) << ", " << describe(loads);
  return os.str();
}
#endif

/// Whether two equilibria are the same (tip within 1e-6 m and unknowns within 1e-4 relative).
CTRFORCE_INLINE bool same_equilibrium(const CosseratResult& a, const CosseratResult& b);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE bool same_equilibrium(const CosseratResult& a, const CosseratResult& b) {
  return (a.tip_position() - b.tip_position()).norm() < 1e-6 &&
         (a.unknowns - b.unknowns).norm() <= 1e-4 * std::max(1.0, a.unknowns.norm());
}
#endif

}  // namespace detail

/// Every distinct equilibrium the search reaches at (q, loads), each with its energy and
/// stability, sorted by energy (lowest first). Starts, `branch_starts` of them at most: the
/// cold guess, load continuation from the unloaded state, the unknowns of `seed` (if given)
/// perturbed along each unknown, and symmetry-breaking homotopies (a lateral force, a rotated
/// inner tube) continued back to the given problem. `seed_is_cold_solution`: the seed is what
/// the cold guess converges to at (q, loads) (try_solve's first solution): it is kept as found
/// instead of solved again.
CTRFORCE_INLINE std::vector<CosseratResult> find_equilibria(const CosseratModel& model, CosseratWorkspace& ws,
                                                            const Actuation& q, const Loads& loads,
                                                            const CosseratResult* seed = nullptr,
                                                            bool seed_is_cold_solution = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE std::vector<CosseratResult> find_equilibria(const CosseratModel& model, CosseratWorkspace& ws,
                                                            const Actuation& q, const Loads& loads,
                                                            const CosseratResult* seed, bool seed_is_cold_solution) {
  q.validate(model.robot());
  loads.validate(q.robot_length());
  detail::WorkspaceLock lock(ws);
  const int nu = model.unknown_count();
  const int budget = model.options().branch_starts;
  ws.stability_reuse.reset();  // the search leaves the path: its next step is tested
  std::vector<CosseratResult> found;
  int tried = 0;
  auto keep = [&](CosseratResult r) {
    if (!r.converged()) return;
    for (const auto& f : found)
      if (detail::same_equilibrium(f, r)) return;
    found.push_back(std::move(r));
  };
  auto from_guess = [&](Eigen::VectorXd x) {
    if (tried++ >= budget) return;
    detail::ShootingSolve solve(model, ws, q);
    const bool ok = solve.solve(q, loads, x, false);
    keep(solve.result(q, loads, x, ok));
  };
  // Homotopy: solve the perturbed problem (q0, loads0), then continue linearly to (q, loads).
  auto from_homotopy = [&](const Actuation& q0, const Loads& extra) {
    if (tried++ >= budget) return;
    detail::ShootingSolve solve(model, ws, q);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(nu);
    Loads l0 = loads;
    for (const auto& f : extra.point_forces) l0.point_forces.push_back(f);
    if (!solve.solve(q0, l0, x, false)) return;
    solver::ContinuationOptions co;
    co.max_steps = model.options().max_continuation_steps;
    Actuation ql = q;
    Loads ll;
    const solver::ContinuationSummary cs = solver::continuation(
        [&](double lambda, Eigen::VectorXd& xl) {
          ql.alpha = q0.alpha + lambda * (q.alpha - q0.alpha);
          ll = loads;
          for (const auto& f : extra.point_forces) ll.point_forces.push_back({f.s, (1.0 - lambda) * f.force_world});
          solve.shooting().prepare(ql, ll, 1.0);
          return solve.newton(xl, false);
        },
        x, co);
    if (!cs.converged) return;
    solve.shooting().prepare(q, loads, 1.0);
    const bool ok = solve.newton(x, false);
    keep(solve.result(q, loads, x, ok));
  };

  if (seed && seed_is_cold_solution) {  // the cold guess, solved already
    ++tried;
    keep(*seed);
  } else {  // the cold guess (with load continuation on failure)
    detail::ShootingSolve solve(model, ws, q);
    from_guess(loads.empty() ? Eigen::VectorXd::Zero(nu) : solve.load_moment_guess(q, loads));
  }
  const Eigen::Vector3d total = [&] {
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (const auto& p : loads.point_forces) f += p.force_world;
    for (const auto& d : loads.distributed_forces) f += (d.s_end - d.s_begin) * d.force_per_length_world;
    return f;
  }();
  // Lateral forces at the tip, perpendicular to the resultant (or to the base axis when
  // unloaded), half its size (or 0.1 N): they tip a symmetric problem onto one side.
  Eigen::Vector3d axis = total.norm() > 0 ? Eigen::Vector3d(total.normalized()) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  const double size = total.norm() > 0 ? 0.5 * total.norm() : 0.1;
  const Eigen::Vector3d lateral[] = {e1, -e1, e2, -e2};
  for (const Eigen::Vector3d& d : lateral) {
    Loads extra;
    extra.point_forces.push_back({q.robot_length(), size * d});
    from_homotopy(q, extra);
  }
  // Rotated inner tube (the relative rotation sets the torsional branch), rotated back.
  for (double turn : {kPi / 2, -kPi / 2, kPi, -kPi}) {
    Actuation q0 = q;
    q0.alpha(0) += turn;
    from_homotopy(q0, Loads::none());
  }
  // Perturbed unknowns around the seed (or the first equilibrium found).
  const CosseratResult* around = seed ? seed : (found.empty() ? nullptr : &found.front());
  if (around && around->unknowns.size() == nu) {
    const Eigen::VectorXd x0 = model.to_scaled(around->unknowns);
    const double step = 0.5 * kPi / q.robot_length();
    for (int j = 0; j < nu && tried < budget; ++j)
      for (double sign : {1.0, -1.0}) {
        Eigen::VectorXd x = x0;
        x(j) += sign * std::max(step, 0.5 * std::abs(x0(j)));
        from_guess(x);
      }
  }
  std::sort(found.begin(), found.end(),
            [](const CosseratResult& a, const CosseratResult& b) { return a.energy < b.energy; });
  return found;
}
#endif

/// Solve with an explicit workspace (one per thread). `initial_unknowns` null: cold start (the
/// loads' base moment on the unloaded backbone); else a warm start from those unknowns (zero
/// included), reusing the workspace's Jacobian when options.reuse_jacobian. Reports failure in
/// the result; bounded work (max_iterations per Newton attempt, max_continuation_steps).
/// With stability_check and stable_branch, an unstable first solution starts the search of
/// find_equilibria: the stable equilibrium of lowest energy is returned, or a failure saying
/// that only unstable equilibria were found.
/// `all` non-null: the branch search runs whatever the first solution's verdict (seeded with
/// it) and `all` receives every equilibrium it found, lowest energy first (find_equilibria),
/// so that one search serves both the answer and the list.
CTRFORCE_INLINE CosseratResult try_solve(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q,
                                         const Loads& loads, const Eigen::VectorXd* initial_unknowns,
                                         std::vector<CosseratResult>* all = nullptr);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE CosseratResult try_solve(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q,
                                         const Loads& loads, const Eigen::VectorXd* initial_unknowns,
                                         std::vector<CosseratResult>* all) {
  q.validate(model.robot());
  loads.validate(q.robot_length());
  const int nu = model.unknown_count();
  if (initial_unknowns && (initial_unknowns->size() != nu || !initial_unknowns->allFinite()))
    throw InputError("Cosserat warm start: expected " + std::to_string(nu) + " finite unknowns, got " +
                     std::to_string(initial_unknowns->size()));
  CosseratResult result;
  {
    detail::WorkspaceLock lock(ws);
    detail::ShootingSolve solve(model, ws, q);
    const CosseratOptions& opt = model.options();
    const bool warm = initial_unknowns != nullptr;
    Eigen::VectorXd x = warm ? model.to_scaled(*initial_unknowns)
                             : (loads.empty() ? Eigen::VectorXd::Zero(nu) : solve.load_moment_guess(q, loads));
    const bool ok = solve.solve(q, loads, x, warm && opt.reuse_jacobian);
    using Pass = detail::ShootingSolve::Pass;
    result = solve.result(q, loads, x, ok, warm ? Pass::PathStep : Pass::PathStart);
    if (!result.converged()) {
      result.message = detail::failure_message(result, solve, q, loads);
      ws.jacobian.valid = false;
      ws.stability_reuse.reset();
      if (all) all->clear();
      return result;
    }
  }
  const CosseratOptions& opt = model.options();
  const bool search = opt.stability_check && opt.stable_branch && !result.stability.stable;
  if (!search && !all) return result;
  std::vector<CosseratResult> found =
      find_equilibria(model, ws, q, loads, &result, /*seed_is_cold_solution=*/initial_unknowns == nullptr);
  ws.jacobian.valid = false;  // the search left another problem's Jacobian behind
  if (all) *all = found;
  if (!search) return result;
  for (auto& r : found)
    if (r.stability.stable) {
      r.message = "converged (stable branch: the first solution was unstable, margin " +
                  Robot::num(result.stability.margin) + ")";
      return r;
    }
  const CosseratResult* best = &result;
  for (const auto& r : found)
    if (r.stability.margin > best->stability.margin) best = &r;
  std::ostringstream os;
  os.precision(3);
  os << "only unstable equilibria found (" << found.size() << " distinct, best stability margin "
     << best->stability.margin << " at s = " << best->stability.margin_arc_length_m
     << " m); alpha = " << detail::format_vector(q.alpha) << ", beta = " << detail::format_vector(q.beta) << ", "
     << detail::describe(loads) << ". Set stable_branch = false to get the unstable equilibrium";
  result.converged_ = false;
  result.message = os.str();
  return result;
}
#endif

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
  /// Every distinct equilibrium the search reaches (see find_equilibria), lowest energy first;
  /// `seed`: also perturb around that equilibrium.
  std::vector<CosseratResult> equilibria(const Actuation& q, const Loads& loads, const CosseratResult* seed = nullptr) {
    return ctrforce::find_equilibria(*model_, *ws_, q, loads, seed);
  }
  /// solve() and equilibria() from one branch search: throws as solve() does; `all` receives
  /// every equilibrium found (the chosen one among them).
  CosseratResult solve(const Actuation& q, const Loads& loads, std::vector<CosseratResult>& all) {
    return checked(ctrforce::try_solve(*model_, *ws_, q, loads, nullptr, &all));
  }

  /// Scaled shooting residual (1/m) at physical unknowns: [(R^T m)_xy(beta_1) / E_1 I_1,
  /// G_i J_i u_iz(beta_i) / E_1 I_1].
  Eigen::VectorXd shooting_residual(const Actuation& q, const Loads& loads, const Eigen::VectorXd& unknowns);

 private:
  static CosseratResult checked(CosseratResult r) {
    if (!r.converged()) throw ConvergenceError(r.message, r.residual, r.iterations);
    return r;
  }

  std::shared_ptr<const CosseratModel> model_;
  std::unique_ptr<CosseratWorkspace> ws_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SOLVER)
CTRFORCE_INLINE Eigen::VectorXd CosseratSolver::shooting_residual(const Actuation& q, const Loads& loads,
                                                                  const Eigen::VectorXd& unknowns) {
  q.validate(model_->robot());
  loads.validate(q.robot_length());
  if (unknowns.size() != unknown_count())
    throw InputError("shooting_residual: expected " + std::to_string(unknown_count()) + " unknowns, got " +
                     std::to_string(unknowns.size()));
  detail::WorkspaceLock lock(*ws_);
  detail::Shooting shoot(*model_, *ws_);
  shoot.prepare(q, loads, 1.0, /*reduce=*/false);
  Eigen::VectorXd r(unknown_count());
  if (!shoot.integrate(model_->to_scaled(unknowns), r, nullptr))
    r.setConstant(std::numeric_limits<double>::quiet_NaN());
  return r;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SOLVER

}  // namespace ctrforce
