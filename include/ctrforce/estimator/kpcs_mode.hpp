// ctrforce — one mode of the paper's switched observer: the eq. 16 linearisation in scaled
// coordinates and its gain from a Lyapunov solve (Theorem 3, see estimator.hpp).
#pragma once

#include <algorithm>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/lyapunov.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/pcs/types.hpp"

namespace ctrforce {

/// Rows of m.C that are measurements or the force prior (the damping rows come last).
CTRFORCE_INLINE Eigen::Index kpcs_real_rows(const ObserverMode& m, const ObserverOptions& opt, int nf);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_KPCS_MODE)
CTRFORCE_INLINE Eigen::Index kpcs_real_rows(const ObserverMode& m, const ObserverOptions& opt, int nf) {
  return opt.force_damping > 0 ? m.C.rows() - 3 * nf : m.C.rows();
}
#endif

/// The mode linearised at the scaled state z = [F / force_scale; tau0] and actuation q:
///   A = [0, 0; Q J_tauF, Q J_tautau], Q = -gamma J_tautau^T Pi,   C = [J_tauF J_tautau; J_PF J_Ptau]
/// scaled by x = Sx z, y = Sy ys, with the force prior and the scheduled damping rows appended;
/// gain L = W^-1 C^T from (A + theta I)^T W + W (A + theta I) = 2 C^T C. `innovation_scale`:
/// the last sample's |innovation|_inf in position_noise units (schedules the damping).
CTRFORCE_INLINE ObserverMode design_kpcs_mode(const ObserverOptions& opt, const PcsJacobians& J,
                                              const Eigen::VectorXd& z, const Eigen::VectorXd& q, long first_sample,
                                              int index, double innovation_scale);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_KPCS_MODE)
CTRFORCE_INLINE ObserverMode design_kpcs_mode(const ObserverOptions& opt, const PcsJacobians& J,
                                              const Eigen::VectorXd& z, const Eigen::VectorXd& q, long first_sample,
                                              int index, double innovation_scale) {
  const int n = static_cast<int>(J.J_tautau.rows()), nf = static_cast<int>(J.J_tauF.cols()) / 3;
  const int ns = static_cast<int>(J.J_PF.rows()) / 3;
  const int nx = 3 * nf + n, ny = n + 3 * ns;
  Eigen::VectorXd sx(nx), sy(ny);
  sx << Eigen::VectorXd::Constant(3 * nf, opt.force_scale), Eigen::VectorXd::Ones(n) /* tau0 is O(1) 1/m */;
  sy << Eigen::VectorXd::Constant(n, opt.torsion_scale),
      Eigen::VectorXd::Constant(3 * ns, opt.position_noise_or_start());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nx, nx), C(ny, nx);
  const Eigen::MatrixXd Q = -opt.gamma * opt.pi * J.J_tautau.transpose();  // eq. 16
  A.bottomLeftCorner(n, 3 * nf) = Q * J.J_tauF;
  A.bottomRightCorner(n, n) = Q * J.J_tautau;
  C << J.J_tauF, J.J_tautau, J.J_PF, J.J_Ptau;
  ObserverMode m;
  m.index = index;
  m.first_sample = first_sample;
  m.z_lin = z;
  m.q_lin = q;
  m.A = sx.asDiagonal().inverse() * A * sx.asDiagonal();
  m.C = sy.asDiagonal().inverse() * C * sx.asDiagonal();
  const double min_re = m.A.eigenvalues().real().minCoeff();
  m.theta = std::max(opt.theta, -min_re * 1.05 + 1e-9);
  // Pseudo-measurement rows on the forces: the ridge prior eps_R F = 0, then the damping
  // eps_D (F - F_hat) = 0 (see ObserverOptions).
  m.force_damping = opt.force_damping * std::min(1.0, innovation_scale / opt.force_damping_innovation);
  for (double eps : {opt.force_regularization, opt.force_damping > 0 ? std::max(m.force_damping, 1e-12) : 0.0}) {
    if (!(eps > 0)) continue;
    Eigen::MatrixXd C_aug = Eigen::MatrixXd::Zero(m.C.rows() + 3 * nf, nx);
    C_aug.topRows(m.C.rows()) = m.C;
    C_aug.bottomLeftCorner(3 * nf, 3 * nf).diagonal().setConstant(eps);
    m.C = C_aug;
  }
  const ObserverGain g = observer_gain(m.A, m.C, m.theta);
  m.L = g.L;
  // The error dynamics see the real measurements and the prior, not the damping rows.
  const Eigen::Index rows_real = kpcs_real_rows(m, opt, nf);
  m.max_real_eig_design = (m.A - m.L * m.C).eigenvalues().real().maxCoeff();
  m.max_real_eig_closed_loop = (m.A - m.L.leftCols(rows_real) * m.C.topRows(rows_real)).eigenvalues().real().maxCoeff();
  return m;
}
#endif

/// Theorem 3's figures for a mode: W solves the Theorem's own Lyapunov equation
/// (A0 + theta I)^T W + W (A0 + theta I) = -2 I, A0 = A - L C; k = ||L^T W|| / lambda_max(W) and
/// rhs = 0.5 + theta lambda_min(W) / lambda_max(W). The theorem needs Re eig(A0) < -theta
/// strictly; the design may place eigenvalues at -theta, so its theta is taken a hair inside.
/// Computed on request (a diagnostic: one more Lyapunov solve per mode).
struct Theorem3 {
  double theta = 0.0, k = 0.0, rhs = 0.0;
  Eigen::MatrixXd W;
  /// The condition a_11 + k a_21 < rhs, given a_11 and a_21: the Lipschitz bounds of the
  /// drift's and the diffusion's departure from the mode's linear model (ref. [34] of the
  /// paper), in the mode's scaled coordinates.
  bool holds(double a11, double a21) const { return a11 + k * a21 < rhs; }
};

CTRFORCE_INLINE Theorem3 theorem3(const ObserverMode& m);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_KPCS_MODE)
CTRFORCE_INLINE Theorem3 theorem3(const ObserverMode& m) {
  Theorem3 t;
  const Eigen::Index nz = m.A.rows();
  t.theta = std::min(m.theta, -m.max_real_eig_design) * (1.0 - 1e-6);
  const Eigen::MatrixXd A0t = m.A - m.L * m.C + t.theta * Eigen::MatrixXd::Identity(nz, nz);
  const LyapunovResult ly = solve_lyapunov(A0t, -2.0 * Eigen::MatrixXd::Identity(nz, nz));
  t.W = 0.5 * (ly.X + ly.X.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(t.W);
  const double lmin = es.eigenvalues().minCoeff(), lmax = es.eigenvalues().maxCoeff();
  t.k = (m.L.transpose() * t.W).norm() / lmax;
  t.rhs = 0.5 + t.theta * lmin / lmax;
  return t;
}
#endif

}  // namespace ctrforce
