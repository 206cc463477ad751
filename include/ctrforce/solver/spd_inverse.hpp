// Explicit inverse of a symmetric positive definite matrix from its Cholesky factor.
#pragma once

#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace ctrforce::solver {

/// A^-1 from A = L L^T, as LAPACK's potri: first L^-1 (lower triangular), then L^-T L^-1, both
/// by column blocks that skip the zero triangle. About 2 n^3 / 3 flops against 2 n^3 for
/// `llt.solve(Identity)`, which treats the identity as a dense right-hand side. The Kalman
/// estimator inverts its prior and its information matrix every sample, so with many points
/// (3 NF = 150 states) this is most of its dense algebra. The result is exactly symmetric.
inline Eigen::MatrixXd spd_inverse(const Eigen::LLT<Eigen::MatrixXd>& llt) {
  const Eigen::Index n = llt.rows();
  constexpr Eigen::Index kBlock = 32;
  const Eigen::MatrixXd& factor = llt.matrixLLT();  // L in the lower triangle
  // X = L^-1: the columns j..j+b of X are zero above row j, so only L(j:, j:) takes part.
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index j = 0; j < n; j += kBlock) {
    const Eigen::Index b = std::min(kBlock, n - j);
    auto columns = X.block(j, j, n - j, b);
    columns.topRows(b).setIdentity();
    factor.bottomRightCorner(n - j, n - j).triangularView<Eigen::Lower>().solveInPlace(columns);
  }
  // A^-1 = X^T X = sum over row blocks k of X(k, 0:k+b)^T X(k, 0:k+b): rows k..k+b of X are zero
  // right of column k+b, so each block updates the leading (k+b) square only.
  Eigen::MatrixXd inverse = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index k = 0; k < n; k += kBlock) {
    const Eigen::Index b = std::min(kBlock, n - k);
    const Eigen::Index m = k + b;
    inverse.topLeftCorner(m, m).selfadjointView<Eigen::Lower>().rankUpdate(X.block(k, 0, b, m).transpose());
  }
  return inverse.selfadjointView<Eigen::Lower>();
}

}  // namespace ctrforce::solver
