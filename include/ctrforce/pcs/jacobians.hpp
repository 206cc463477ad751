// ctrforce — paper eq. 15: total derivatives of the distal torsions and sensor positions
// through the Fig. 3 fixed point, from differences of the explicit sweep (P held fixed):
// Gamma = chi_P (I - xi_P)^{-1}, J_zF = chi_F + Gamma xi_F, ... (implicit function theorem).
#pragma once

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/pcs/fixed_point.hpp"
#include "ctrforce/solver/num_diff.hpp"

namespace ctrforce::pcs {

/// Difference steps per input (units: N, 1/m, rad, m, m). Inputs differ by orders of magnitude
/// in scale, so each block has its own.
struct JacobianSteps {
  double force = 1e-6, torsion = 1e-6, alpha = 1e-7, beta = 1e-8, position = 1e-8;
};

/// `with_q = false` skips J_tauq and J_Pq (left empty). Forward differences take half the
/// sweeps with O(h) ~ 1e-6 relative error (enough for observer gains).
CTRFORCE_INLINE PcsJacobians jacobians(const Definition& d, const Actuation& q, const Grid& g,
                                       const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                       const Eigen::Matrix3Xd& P, bool with_q, solver::DifferenceScheme scheme,
                                       const JacobianSteps& h = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_JACOBIANS)
CTRFORCE_INLINE PcsJacobians jacobians(const Definition& d, const Actuation& q, const Grid& g,
                                       const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                       const Eigen::Matrix3Xd& P, bool with_q, solver::DifferenceScheme scheme,
                                       const JacobianSteps& h) {
  const int n = d.robot.tube_count(), nf = d.force_count(), ns = d.sensor_count();
  const int ny = n + 3 * nf + 3 * ns;  // [chi; xi; Y]
  PcsState work;
  Grid gq;  // the pieces move with beta: a fresh grid for every perturbed actuation
  auto out = [&](const Actuation& qq, const Eigen::Matrix3Xd& FF, const Eigen::VectorXd& tt,
                 const Eigen::Matrix3Xd& PP) {
    const bool same_q = &qq == &q;
    if (!same_q) make_grid(d, qq, d.options.pieces_per_section, gq);
    sweep(d, qq, same_q ? g : gq, FF, tt, PP, false, false, work);
    Eigen::VectorXd y(ny);
    y << work.tau_L, Eigen::Map<const Eigen::VectorXd>(work.force_points.data(), 3 * nf),
        Eigen::Map<const Eigen::VectorXd>(work.sensor_points.data(), 3 * ns);
    return y;
  };
  const Eigen::VectorXd y0 = out(q, F, tau0, P);
  solver::NumDiffOptions nd;
  nd.scheme = scheme;
  auto block = [&](const Eigen::VectorXd& x0, double step, auto&& f) {
    const Eigen::VectorXd steps = Eigen::VectorXd::Constant(x0.size(), step);
    return solver::numerical_jacobian(f, x0, nd, &steps, &y0);
  };
  using Vec = Eigen::VectorXd;
  const Vec Fv = Eigen::Map<const Vec>(F.data(), 3 * nf), Pv = Eigen::Map<const Vec>(P.data(), 3 * nf);
  const Eigen::MatrixXd dF = block(
      Fv, h.force, [&](const Vec& v) { return out(q, Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, nf), tau0, P); });
  const Eigen::MatrixXd dT = block(tau0, h.torsion, [&](const Vec& v) { return out(q, F, v, P); });
  const Eigen::MatrixXd dP = block(Pv, h.position, [&](const Vec& v) {
    return out(q, F, tau0, Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, nf));
  });
  Eigen::MatrixXd dQ(ny, 0);
  if (with_q) {
    Vec steps(2 * n);
    steps << Vec::Constant(n, h.alpha), Vec::Constant(n, h.beta);
    dQ = solver::numerical_jacobian([&](const Vec& v) { return out(Actuation::from_q(v, n), F, tau0, P); }, q.q(), nd,
                                    &steps, &y0);
  }
  const Eigen::MatrixXd xi_P = dP.middleRows(n, 3 * nf);
  const Eigen::MatrixXd I_minus = Eigen::MatrixXd::Identity(3 * nf, 3 * nf) - xi_P;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(I_minus);
  if (nf > 0 && lu.rank() < 3 * nf)
    throw ConvergenceError("PCS Jacobians: I - d xi/dP is singular (the fixed point of Fig. 3 is degenerate)", 0, 0);
  PcsJacobians J;
  auto total = [&](const Eigen::MatrixXd& D, Eigen::MatrixXd& Jtau, Eigen::MatrixXd& JY, Eigen::MatrixXd& JP) {
    JP = nf ? Eigen::MatrixXd(lu.solve(D.middleRows(n, 3 * nf))) : Eigen::MatrixXd::Zero(0, D.cols());
    Jtau = D.topRows(n) + (nf ? Eigen::MatrixXd(dP.topRows(n) * JP) : Eigen::MatrixXd::Zero(n, D.cols()));
    JY = D.bottomRows(3 * ns) +
         (nf ? Eigen::MatrixXd(dP.bottomRows(3 * ns) * JP) : Eigen::MatrixXd::Zero(3 * ns, D.cols()));
  };
  total(dF, J.J_tauF, J.J_PF, J.J_forcepoints_F);
  total(dT, J.J_tautau, J.J_Ptau, J.J_forcepoints_tau);
  if (with_q) total(dQ, J.J_tauq, J.J_Pq, J.J_forcepoints_q);
  J.fixed_point_inverse = nf ? Eigen::MatrixXd(lu.inverse()) : Eigen::MatrixXd::Zero(0, 0);
  J.Gamma = dP.topRows(n) * J.fixed_point_inverse;
  return J;
}
#endif

}  // namespace ctrforce::pcs
