// ctrforce — the force-point fixed point P = xi(q, F, P, tau0) of the paper's Fig. 3: the
// internal moments need the force-point positions, which depend on the moments.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/pcs/sweep.hpp"
#include "ctrforce/pcs/tangent.hpp"
#include "ctrforce/solver/newton.hpp"

namespace ctrforce::pcs {

/// Plain iteration must contract at least this much per step, else Newton takes over.
constexpr double kPlainContraction = 0.5;

namespace detail {

/// Iterate P <- P + K (xi(P) - P) while it contracts: K = chord (simplified Newton with
/// Broyden updates of K = -J_G^{-1}) if given, else I (the plain iteration of Fig. 3). Returns
/// the iterations used; `out` holds the last sweep, `P` the current point.
CTRFORCE_INLINE int contract(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                             const Eigen::VectorXd& tau0, Eigen::Matrix3Xd& P, const Eigen::MatrixXd* chord,
                             double tol_P, int max_sweeps, PcsState& out);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_FIXED_POINT)
CTRFORCE_INLINE int contract(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                             const Eigen::VectorXd& tau0, Eigen::Matrix3Xd& P, const Eigen::MatrixXd* chord,
                             double tol_P, int max_sweeps, PcsState& out) {
  const int nf = d.force_count(), nf3 = 3 * nf;
  const bool use_chord = chord && chord->rows() == nf3 && chord->cols() == nf3;
  Eigen::MatrixXd K = use_chord ? *chord : Eigen::MatrixXd();
  Eigen::VectorXd g_prev, s_prev;
  double previous = std::numeric_limits<double>::infinity();
  int it = 0;
  for (; it < max_sweeps; ++it) {
    sweep(d, q, g, F, tau0, P, false, false, out);
    out.fixed_point_change = (out.force_points - P).colwise().norm().maxCoeff();
    if (!std::isfinite(out.fixed_point_change)) return it;
    if (out.fixed_point_change <= tol_P) {
      P = out.force_points;
      out.converged = true;
      return it + 1;
    }
    // Broyden steps on a stale chord may start slowly; the plain iteration must contract.
    if (out.fixed_point_change > (use_chord ? 1.0 : kPlainContraction) * previous) return it;
    previous = out.fixed_point_change;
    if (use_chord) {
      const Eigen::Matrix3Xd diff = out.force_points - P;
      const Eigen::VectorXd gk = Eigen::Map<const Eigen::VectorXd>(diff.data(), nf3);  // G(P) = xi(P) - P
      if (it > 0) {  // Sherman-Morrison update of K with the secant y = G_k - G_{k-1}
        const Eigen::VectorXd y = gk - g_prev, Ky = K * y;
        const double denom = s_prev.dot(Ky);
        if (std::abs(denom) > 1e-300) K -= (s_prev + Ky) * (s_prev.transpose() * K) / denom;
      }
      s_prev = K * gk;
      g_prev = gk;
      P += Eigen::Map<const Eigen::Matrix3Xd>(s_prev.data(), 3, nf);
    } else {
      P = out.force_points;
    }
  }
  return it;
}
#endif

/// The fixed point from one start (the guess, or the unloaded shape without one).
CTRFORCE_INLINE PcsState fixed_point_from(const Definition& d, const Actuation& q, const Grid& g,
                                          const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                          const Eigen::Matrix3Xd* P_guess, bool record, const Eigen::MatrixXd* chord,
                                          double tol_P, int max_sweeps);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_FIXED_POINT)
CTRFORCE_INLINE PcsState fixed_point_from(const Definition& d, const Actuation& q, const Grid& g,
                                          const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                          const Eigen::Matrix3Xd* P_guess, bool record, const Eigen::MatrixXd* chord,
                                          double tol_P, int max_sweeps) {
  const int nf = d.force_count(), nf3 = 3 * nf;
  PcsState out;
  Eigen::Matrix3Xd P;
  if (P_guess && P_guess->cols() == nf) {
    P = *P_guess;
  } else {
    sweep(d, q, g, Eigen::Matrix3Xd::Zero(3, nf), tau0, Eigen::Matrix3Xd::Zero(3, nf), false, false, out);
    P = out.force_points;
  }
  if (nf == 0 || F.isZero(0.0)) {
    sweep(d, q, g, F, tau0, P, false, record, out);
    out.converged = true;
    return out;
  }
  int iterations = contract(d, q, g, F, tau0, P, chord, tol_P, max_sweeps, out);
  if (!out.converged && iterations < max_sweeps) {
    // Large loads make xi_P expansive (and a chord from elsewhere can be poor): damped Newton
    // on G(P) = xi(P) - P with the analytic Jacobian d xi/dP - I (one explicit tangent pass).
    PcsState work;
    auto G = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r) {
      sweep(d, q, g, F, tau0, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf), false, false, work);
      r = Eigen::Map<const Eigen::VectorXd>(work.force_points.data(), nf3) - x;
      return r.allFinite();
    };
    auto dG = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
      if (!G(x, r)) return false;
      J = fixed_point_derivative(d, q, g, F, tau0, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf));
      J.diagonal().array() -= 1.0;
      return J.allFinite();
    };
    solver::NewtonOptions opt;
    opt.norm = solver::Norm::Euclidean;
    opt.residual_tolerance = tol_P;
    opt.step_tolerance = tol_P;
    opt.max_iterations = std::max(1, (max_sweeps - iterations) / 4);  // an iteration: a Jacobian and a sweep
    opt.max_line_search_steps = 10;
    opt.nonmonotone = true;  // near a fold |G| has shallow minima without a root: walk on
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(P.data(), nf3);
    const solver::NewtonSummary s = solver::newton_solve(G, dG, x, opt);
    // Counted as sweeps (a tangent pass costs about two): the caller's measure of effort.
    iterations += s.residual_evaluations + 3 * s.jacobian_evaluations;
    P = Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf);
    sweep(d, q, g, F, tau0, P, false, false, out);
    out.fixed_point_change = (out.force_points - P).colwise().norm().maxCoeff();
    out.converged = s.converged() && std::isfinite(out.fixed_point_change);
  }
  out.fixed_point_iterations = iterations;
  if (record) {
    const bool conv = out.converged;
    const double change = out.fixed_point_change;
    sweep(d, q, g, F, tau0, P, false, true, out);
    out.converged = conv;
    out.fixed_point_iterations = iterations;
    out.fixed_point_change = change;
  }
  return out;
}
#endif

}  // namespace detail

/// The P fixed point from `P_guess` (simplified Newton when `chord` = (I - d xi/dP)^{-1} from a
/// nearby linearisation is given); if that start fails (under large loads a guess can lie
/// outside the basin of the solution), once more from the unloaded shape. `tolerance` <= 0:
/// options.fixed_point_tolerance. `max_sweeps` > 0: a quick answer or none (at most that many
/// sweeps, no second start), for trial points a caller can do without.
CTRFORCE_INLINE PcsState fixed_point(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                                     const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd* P_guess, bool record,
                                     const Eigen::MatrixXd* chord = nullptr, double tolerance = -1.0,
                                     int max_sweeps = -1);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_FIXED_POINT)
CTRFORCE_INLINE PcsState fixed_point(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                                     const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd* P_guess, bool record,
                                     const Eigen::MatrixXd* chord, double tolerance, int max_sweeps) {
  const double tol_P = tolerance > 0 ? tolerance : d.options.fixed_point_tolerance;
  const int limit = max_sweeps > 0 ? std::min(max_sweeps, d.options.max_fixed_point_iterations)
                                   : d.options.max_fixed_point_iterations;
  PcsState st = detail::fixed_point_from(d, q, g, F, tau0, P_guess, record, chord, tol_P, limit);
  if (st.converged || !P_guess || max_sweeps > 0) return st;
  PcsState cold = detail::fixed_point_from(d, q, g, F, tau0, nullptr, record, nullptr, tol_P, limit);
  cold.fixed_point_iterations += st.fixed_point_iterations;
  return cold.converged ? cold : st;
}
#endif

}  // namespace ctrforce::pcs
