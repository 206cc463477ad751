// ctrforce — natural-parameter continuation: walk a solution from lambda = 0 (known) to
// lambda = 1 with adaptive steps and a secant predictor. Load continuation of the Cosserat
// shooting, the PCS torsion solve, and the estimator's homotopy between model evaluations.
#pragma once

#include <algorithm>
#include <sstream>
#include <string>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce::solver {

struct ContinuationOptions {
  double initial_step = 0.25;  ///< first parameter step
  double growth = 1.5;         ///< step factor after a success
  double shrink = 0.5;         ///< step factor after a failure
  double min_step = 1e-4;      ///< give up below this step (a limit point or a snap)
  int max_steps = 60;          ///< attempts, successful or not
  bool secant_predictor = true;

  void validate(const std::string& source = "ContinuationOptions") const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SOLVER_CONTINUATION)
CTRFORCE_INLINE void ContinuationOptions::validate(const std::string& source) const {
  auto fail = [&](const char* field, double v, const char* rule) {
    std::ostringstream os;
    os << source << ": " << field << " = " << v << " " << rule;
    throw InputError(os.str());
  };
  if (!(initial_step > 0 && initial_step <= 1)) fail("initial_step", initial_step, "must be in (0, 1]");
  if (!(growth >= 1)) fail("growth", growth, "must be >= 1");
  if (!(shrink > 0 && shrink < 1)) fail("shrink", shrink, "must be in (0, 1)");
  if (!(min_step > 0)) fail("min_step", min_step, "must be > 0");
  if (max_steps < 1) fail("max_steps", max_steps, "must be >= 1");
}
#endif  // CTRFORCE_DEFINE_SOLVER_CONTINUATION

struct ContinuationSummary {
  bool converged = false;
  int steps = 0;           ///< attempts made
  double parameter = 0.0;  ///< last parameter reached
  std::string message;
};

/// `solve_at(lambda, x) -> bool`: x holds the predicted start on entry and the solution on
/// success. `x`: the solution at lambda = 0 on entry; the one at lambda = 1 on success
/// (unchanged on failure). `initial_tangent` (dx/dlambda at lambda = 0, if given) predicts the
/// steps out of lambda = 0, where no secant exists yet.
template <typename SolveAt>
ContinuationSummary continuation(SolveAt&& solve_at, Eigen::VectorXd& x, const ContinuationOptions& opt,
                                 const Eigen::VectorXd* initial_tangent = nullptr) {
  ContinuationSummary sum;
  Eigen::VectorXd current = x, previous = x;
  double lambda = 0.0, lambda_previous = 0.0, step = opt.initial_step;
  while (sum.steps < opt.max_steps) {
    ++sum.steps;
    const double target = std::min(1.0, lambda + step);
    Eigen::VectorXd trial = current;
    if (opt.secant_predictor && lambda > lambda_previous)
      trial += (target - lambda) / (lambda - lambda_previous) * (current - previous);
    else if (initial_tangent && lambda == 0.0)
      trial += target * *initial_tangent;
    if (solve_at(target, trial)) {
      previous = current;
      lambda_previous = lambda;
      current = trial;
      lambda = target;
      sum.parameter = lambda;
      if (lambda >= 1.0) {
        x = current;
        sum.converged = true;
        sum.message = "converged";
        return sum;
      }
      step *= opt.growth;
    } else {
      step *= opt.shrink;
      if (step < opt.min_step) {
        std::ostringstream os;
        os << "continuation step fell below " << opt.min_step << " at parameter " << lambda
           << " (a limit point or snap?)";
        sum.message = os.str();
        return sum;
      }
    }
  }
  sum.message =
      "continuation step limit " + std::to_string(opt.max_steps) + " reached at parameter " + std::to_string(lambda);
  return sum;
}

}  // namespace ctrforce::solver
