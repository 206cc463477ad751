// ctrforce — continuous Lyapunov equation A^T X + X A = Q by Bartels-Stewart on Eigen's real
// Schur form (Bartels & Stewart 1972), and the observer gain design of docs/design.md §3.
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce {

struct LyapunovResult {
  Eigen::MatrixXd X;
  double residual = 0.0;  ///< ||A^T X + X A - Q||_F / max(1, ||Q||_F)
};

/// Solve A^T X + X A = Q. Unique iff no two eigenvalues of A sum to zero; throws InputError
/// (with the offending eigenvalue pair's block) otherwise. Q symmetric gives X symmetric.
CTRFORCE_INLINE LyapunovResult solve_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_LYAPUNOV)
CTRFORCE_INLINE LyapunovResult solve_lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  if (A.cols() != n || Q.rows() != n || Q.cols() != n)
    throw InputError("solve_lyapunov: A and Q must be square and of the same size");
  if (!A.allFinite() || !Q.allFinite()) throw InputError("solve_lyapunov: A or Q has a non-finite entry");
  Eigen::RealSchur<Eigen::MatrixXd> schur(A);
  const Eigen::MatrixXd& T = schur.matrixT();  // A = U T U^T, T quasi upper triangular
  const Eigen::MatrixXd& U = schur.matrixU();
  const Eigen::MatrixXd C = U.transpose() * Q * U;
  // Diagonal blocks of T (1x1 or 2x2).
  std::vector<Eigen::Index> start;
  for (Eigen::Index i = 0; i < n;) {
    start.push_back(i);
    i += (i + 1 < n && T(i + 1, i) != 0.0) ? 2 : 1;
  }
  start.push_back(n);
  const int blocks = static_cast<int>(start.size()) - 1;
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, n);
  // T^T Y + Y T = C, block (k, l): T_kk^T Y_kl + Y_kl T_ll = C_kl - sum_{p<k} T_pk^T Y_pl
  // - sum_{q<l} Y_kq T_ql; solved in increasing l, then k.
  for (int l = 0; l < blocks; ++l) {
    const Eigen::Index l0 = start[l], ln = start[l + 1] - start[l];
    for (int k = 0; k < blocks; ++k) {
      const Eigen::Index k0 = start[k], kn = start[k + 1] - start[k];
      Eigen::MatrixXd rhs = C.block(k0, l0, kn, ln);
      if (k0 > 0) rhs -= T.block(0, k0, k0, kn).transpose() * Y.block(0, l0, k0, ln);
      if (l0 > 0) rhs -= Y.block(k0, 0, kn, l0) * T.block(0, l0, l0, ln);
      // Kronecker form of the small block equation: (I (x) Tkk^T + Tll^T (x) I) vec(Y) = vec(rhs).
      const Eigen::MatrixXd Tkk = T.block(k0, k0, kn, kn), Tll = T.block(l0, l0, ln, ln);
      Eigen::MatrixXd K = Eigen::MatrixXd::Zero(kn * ln, kn * ln);
      for (Eigen::Index j = 0; j < ln; ++j)
        for (Eigen::Index i = 0; i < ln; ++i) {
          K.block(j * kn, i * kn, kn, kn) += Tll(i, j) * Eigen::MatrixXd::Identity(kn, kn);
          if (i == j) K.block(j * kn, j * kn, kn, kn) += Tkk.transpose();
        }
      Eigen::FullPivLU<Eigen::MatrixXd> lu(K);
      if (lu.rank() < K.rows()) {
        std::ostringstream os;
        os << "solve_lyapunov: A has eigenvalues lambda_i + lambda_j = 0 (Schur blocks " << k << ", " << l
           << "); the solution is not unique";
        throw InputError(os.str());
      }
      const Eigen::VectorXd v = lu.solve(Eigen::Map<const Eigen::VectorXd>(rhs.data(), rhs.size()));
      Y.block(k0, l0, kn, ln) = Eigen::Map<const Eigen::MatrixXd>(v.data(), kn, ln);
    }
  }
  LyapunovResult out;
  out.X = U * Y * U.transpose();
  out.residual = (A.transpose() * out.X + out.X * A - Q).norm() / std::max(1.0, Q.norm());
  return out;
}
#endif

/// Observer gain with decay rate theta (docs/design.md §3, dual of Bass's method): W solves
/// (A + theta I)^T W + W (A + theta I) = 2 C^T C and L = W^{-1} C^T, which puts every
/// eigenvalue of A - L C at real part <= -theta (V = e^T W e decays at rate 2 theta).
/// Requires theta > -min Re eig(A) and (A, C) observable (else W is singular: InputError).
struct ObserverGain {
  Eigen::MatrixXd L;
  Eigen::MatrixXd W;
  double theta = 0.0;
  double lyapunov_residual = 0.0;
};

CTRFORCE_INLINE ObserverGain observer_gain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C, double theta);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_LYAPUNOV)
CTRFORCE_INLINE ObserverGain observer_gain(const Eigen::MatrixXd& A, const Eigen::MatrixXd& C, double theta) {
  const Eigen::Index n = A.rows();
  const Eigen::MatrixXd At = A + theta * Eigen::MatrixXd::Identity(n, n);
  // Ã = -(A + theta I) is Hurwitz: Ã^T W + W Ã = -2 C^T C has W = int e^{Ã^T t} 2C^T C e^{Ã t} dt >= 0.
  const LyapunovResult ly = solve_lyapunov(-At, -2.0 * C.transpose() * C);
  Eigen::MatrixXd W = 0.5 * (ly.X + ly.X.transpose());
  Eigen::LDLT<Eigen::MatrixXd> ldlt(W);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
      ldlt.vectorD().minCoeff() <= 1e-14 * ldlt.vectorD().maxCoeff()) {
    std::ostringstream os;
    os << "observer_gain: W is not positive definite (theta = " << theta
       << " must exceed -min Re eig(A), and (A, C) must be observable)";
    throw InputError(os.str());
  }
  ObserverGain g;
  g.W = W;
  g.L = ldlt.solve(C.transpose());
  g.theta = theta;
  g.lyapunov_residual = ly.residual;
  return g;
}
#endif

}  // namespace ctrforce
