// ctrforce — damped Newton for square nonlinear systems r(x) = 0 (Options in, Summary out, as
// Ceres' Solver::Options / Summary): Armijo backtracking, an optional trust radius on the step,
// and Broyden's good update between fresh Jacobians. Cosserat shooting, the PCS torsion solve
// and the PCS fixed point all use it.
#pragma once

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/solver/num_diff.hpp"

namespace ctrforce::solver {

enum class Norm { Infinity, Euclidean };

inline double norm_of(const Eigen::VectorXd& r, Norm norm) {
  if (!r.allFinite()) return std::numeric_limits<double>::infinity();
  return norm == Norm::Infinity ? r.lpNorm<Eigen::Infinity>() : r.norm();
}

enum class NewtonTermination {
  Converged,
  IterationLimit,
  LineSearchStalled,  ///< no step along the Newton direction reduced the residual
  Stagnated,          ///< accepted steps kept reducing the residual by too little (a shallow minimum)
  RankDeficientJacobian,
  EvaluationFailed,  ///< the residual has no value at the initial guess
};

struct NewtonOptions {
  /// Converged when norm(r) <= residual_tolerance ...
  double residual_tolerance = 1e-9;
  /// ... or when an accepted step is at most this long (inf norm of the step; 0: off).
  double step_tolerance = 0.0;
  int max_iterations = 30;
  Norm norm = Norm::Infinity;
  /// Step halvings tried per iteration before the line search gives up.
  int max_line_search_steps = 12;
  /// Armijo constant c: a step t is accepted when norm(r(x + t dx)) <= (1 - c t) norm(r(x)).
  double sufficient_decrease = 1e-4;
  /// Broyden's good update instead of a fresh Jacobian after a full step that reduced the
  /// residual by at least the factor `fresh_jacobian_ratio` (quasi-Newton: one residual per
  /// iteration instead of a Jacobian).
  bool broyden = false;
  double fresh_jacobian_ratio = 0.1;
  /// Non-monotone fallback: when the line search fails with a fresh Jacobian, take its
  /// shortest step anyway (if the residual is finite there) instead of stopping. It lets the
  /// iteration leave a shallow local minimum of norm(r) where no root is near; the iteration
  /// limit bounds the cost.
  bool nonmonotone = false;
  /// Stop (Stagnated) after this many consecutive accepted steps that each left more than
  /// `stagnation_ratio` of the residual (0: off). Near a shallow minimum of norm(r) with no root
  /// close by, the line search creeps on with tiny steps (a fresh Jacobian and a dozen residuals
  /// per iteration) until the iteration limit; a caller with a fallback (load continuation)
  /// does better to stop early.
  int max_stagnant_iterations = 0;
  double stagnation_ratio = 0.9;
  /// Trust radius on the step (inf norm): max(max_step, max_step_relative * |x|_inf).
  double max_step = std::numeric_limits<double>::infinity();
  double max_step_relative = 0.0;

  void validate(const std::string& source = "NewtonOptions") const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SOLVER_NEWTON)
CTRFORCE_INLINE void NewtonOptions::validate(const std::string& source) const {
  auto fail = [&](const char* field, double v, const char* rule) {
    std::ostringstream os;
    os << source << ": " << field << " = " << v << " " << rule;
    throw InputError(os.str());
  };
  if (!(residual_tolerance > 0)) fail("residual_tolerance", residual_tolerance, "must be > 0");
  if (!(step_tolerance >= 0)) fail("step_tolerance", step_tolerance, "must be >= 0");
  if (max_iterations < 1) fail("max_iterations", max_iterations, "must be >= 1");
  if (max_line_search_steps < 1) fail("max_line_search_steps", max_line_search_steps, "must be >= 1");
  if (!(sufficient_decrease >= 0 && sufficient_decrease < 1))
    fail("sufficient_decrease", sufficient_decrease, "must be in [0, 1)");
  if (!(fresh_jacobian_ratio > 0 && fresh_jacobian_ratio <= 1))
    fail("fresh_jacobian_ratio", fresh_jacobian_ratio, "must be in (0, 1]");
  if (!(max_step > 0)) fail("max_step", max_step, "must be > 0");
  if (!(max_step_relative >= 0)) fail("max_step_relative", max_step_relative, "must be >= 0");
  if (max_stagnant_iterations < 0) fail("max_stagnant_iterations", max_stagnant_iterations, "must be >= 0");
  if (!(stagnation_ratio > 0 && stagnation_ratio < 1)) fail("stagnation_ratio", stagnation_ratio, "must be in (0, 1)");
}
#endif  // CTRFORCE_DEFINE_SOLVER_NEWTON

struct NewtonSummary {
  NewtonTermination termination = NewtonTermination::EvaluationFailed;
  int iterations = 0;
  int jacobian_evaluations = 0;
  int residual_evaluations = 0;
  double residual = std::numeric_limits<double>::infinity();  ///< final norm(r)
  std::vector<double> residual_history;                       ///< norm(r) at every accepted point
  std::string message;                                        ///< why it stopped, with the residual

  bool converged() const { return termination == NewtonTermination::Converged; }
};

/// A Jacobian kept between solves (warm starts along a path reuse it).
struct JacobianCache {
  Eigen::MatrixXd J;
  bool valid = false;
};

/// Solve r(x) = 0 from x (in: the guess, out: the last accepted point).
///   residual(x, r) -> bool        r at x; false where the residual has no value (e.g. ODE failure)
///   jacobian(x, r, J) -> bool     r and dr/dx at x
/// `cache`: with `reuse` and a valid cached Jacobian, starts from it (no Jacobian at x); on
/// return it holds the last Jacobian, valid if the solve converged.
template <typename Residual, typename Jacobian>
NewtonSummary newton_solve(Residual&& residual, Jacobian&& jacobian, Eigen::VectorXd& x, const NewtonOptions& opt,
                           JacobianCache* cache = nullptr, bool reuse = false) {
  const Eigen::Index n = x.size();
  NewtonSummary sum;
  Eigen::VectorXd r(n), r_trial(n), x_trial(n);
  Eigen::MatrixXd J_local;
  Eigen::MatrixXd& J = cache ? cache->J : J_local;
  auto finish = [&](NewtonTermination why, const std::string& text) {
    sum.termination = why;
    // Formatted where someone reads it: a stream per converged solve was 2 % of a warm one.
    if (why == NewtonTermination::Converged || why == NewtonTermination::EvaluationFailed) {
      sum.message = text;
    } else {
      std::ostringstream os;
      os.precision(3);
      os << text << " at residual " << sum.residual;
      sum.message = os.str();
    }
    if (cache) cache->valid = why == NewtonTermination::Converged;
    return sum;
  };
  auto refresh = [&]() {
    ++sum.jacobian_evaluations;
    return jacobian(x, r, J);
  };
  bool fresh = true;
  int stagnant = 0;
  if (cache && reuse && cache->valid && J.rows() == n && J.cols() == n) {
    ++sum.residual_evaluations;
    fresh = !residual(x, r);
  }
  if (fresh && !refresh()) return finish(NewtonTermination::EvaluationFailed, "no residual at the initial guess");
  sum.residual = norm_of(r, opt.norm);
  sum.residual_history.push_back(sum.residual);
  for (int it = 0; it < opt.max_iterations; ++it) {
    if (sum.residual <= opt.residual_tolerance) return finish(NewtonTermination::Converged, "converged");
    ++sum.iterations;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(J);
    if (!J.allFinite() || lu.rank() < n) {
      if (fresh) return finish(NewtonTermination::RankDeficientJacobian, "rank-deficient Jacobian");
      if (!refresh()) return finish(NewtonTermination::EvaluationFailed, "no residual at the current point");
      fresh = true;
      sum.residual = norm_of(r, opt.norm);
      continue;
    }
    Eigen::VectorXd dx = -lu.solve(r);
    const double radius = std::max(opt.max_step, opt.max_step_relative * x.lpNorm<Eigen::Infinity>());
    const double length = dx.lpNorm<Eigen::Infinity>();
    if (length > radius) dx *= radius / length;
    double t = 1.0, trial = std::numeric_limits<double>::infinity();
    bool accepted = false;
    for (int ls = 0; ls < opt.max_line_search_steps; ++ls) {
      x_trial = x + t * dx;
      ++sum.residual_evaluations;
      trial = residual(x_trial, r_trial) ? norm_of(r_trial, opt.norm) : std::numeric_limits<double>::infinity();
      accepted = trial <= (1.0 - opt.sufficient_decrease * t) * sum.residual;
      if (accepted || ls + 1 == opt.max_line_search_steps) break;
      t *= 0.5;
    }
    const bool forced = !accepted && fresh && opt.nonmonotone && std::isfinite(trial);
    if (!accepted && !forced) {
      if (fresh) return finish(NewtonTermination::LineSearchStalled, "line search stalled");
      if (!refresh()) return finish(NewtonTermination::EvaluationFailed, "no residual at the current point");
      fresh = true;  // the quasi-Newton Jacobian was stale: retry from the same point
      sum.residual = norm_of(r, opt.norm);
      continue;
    }
    const Eigen::VectorXd sx = x_trial - x, yr = r_trial - r;
    const double previous = sum.residual;
    x = x_trial;
    r = r_trial;
    sum.residual = trial;
    sum.residual_history.push_back(trial);
    if (sum.residual <= opt.residual_tolerance) return finish(NewtonTermination::Converged, "converged");
    if (!forced && opt.step_tolerance > 0 && sx.lpNorm<Eigen::Infinity>() <= opt.step_tolerance)
      return finish(NewtonTermination::Converged, "converged (step below tolerance)");
    stagnant = trial > opt.stagnation_ratio * previous ? stagnant + 1 : 0;
    if (opt.max_stagnant_iterations > 0 && stagnant >= opt.max_stagnant_iterations)
      return finish(NewtonTermination::Stagnated, "stagnated (" + std::to_string(stagnant) + " steps each left over " +
                                                      std::to_string(static_cast<int>(100 * opt.stagnation_ratio)) +
                                                      " % of the residual)");
    if (!opt.broyden || t < 1.0 || sum.residual > opt.fresh_jacobian_ratio * previous) {
      if (!refresh()) return finish(NewtonTermination::EvaluationFailed, "no residual at the current point");
      fresh = true;
      sum.residual = norm_of(r, opt.norm);
    } else {
      J += (yr - J * sx) * sx.transpose() / sx.squaredNorm();  // Broyden's good update
      fresh = false;
    }
  }
  if (sum.residual <= opt.residual_tolerance) return finish(NewtonTermination::Converged, "converged");
  return finish(NewtonTermination::IterationLimit,
                "iteration limit " + std::to_string(opt.max_iterations) + " reached");
}

/// Jacobian callable by forward differences of `residual` (for newton_solve), with the step
/// rule of NumDiffOptions (num_diff.hpp); one residual per column. Unlike numerical_jacobian it
/// propagates a residual that has no value at a perturbed point.
template <typename Residual>
auto forward_difference_jacobian(Residual& residual, double relative_step, double absolute_step) {
  NumDiffOptions nd;
  nd.scheme = DifferenceScheme::Forward;
  nd.relative_step = relative_step;
  nd.absolute_step = absolute_step;
  return [&residual, nd](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
    if (!residual(x, r)) return false;
    J.resize(r.size(), x.size());
    Eigen::VectorXd xp = x, rp(r.size());
    for (Eigen::Index j = 0; j < x.size(); ++j) {
      const double h = nd.step(x(j));
      xp(j) = x(j) + h;
      if (!residual(xp, rp)) return false;
      J.col(j) = (rp - r) / h;
      xp(j) = x(j);
    }
    return true;
  };
}

}  // namespace ctrforce::solver
