// ctrforce — a distributed load on the robot's exterior in K per-length basis functions, as the
// PCS model (point forces only) takes it. The functions are hats on K equally spaced nodes from
// the base to the tip (K = 1: one uniform load over the robot). Each element between two nodes
// is cut into `cells` cells (default kCellsPerElement), and a point force at each cell's
// midpoint carries that cell's share of every function (the midpoint rule is exact for the
// hats' integrals, and the lumped load's moment about any point outside a cell is exact for a
// uniform load on it). One cell per element is the default: with three sensors the sensors
// cannot resolve the load within an element anyway (more cells measured no better resultant,
// BENCHMARKS.md), and each point force costs a fixed point's three unknowns.
// A coefficient c_j (3, N) is the resultant of its function: the load's resultant is the sum
// of the coefficients and its per-length value at node j is c_j / (width_j L).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce::pcs {

struct LoadBasis {
  static constexpr int kCellsPerElement = 1;
  static constexpr int kMaxFunctions = 16;

  std::vector<double> node_fractions;   ///< (K) the nodes, fractions of beta_1 (0 .. 1)
  std::vector<double> point_fractions;  ///< (NQ) the point forces' locations, fractions of beta_1
  Eigen::MatrixXd weights;              ///< (NQ, K) point force p's share of coefficient j
  Eigen::VectorXd widths;               ///< (K) each function's integral / L (its node's share of the length)
  /// (K) each function's centroid as the point forces carry it, fraction of beta_1 (the hat's
  /// own within (h / kCellsPerElement)^2 / 2 at the ends, exact inside)
  Eigen::VectorXd centroids;

  bool empty() const { return weights.size() == 0; }
  int functions() const { return static_cast<int>(weights.cols()); }
  int points() const { return static_cast<int>(weights.rows()); }

  /// K hats on nodes k/(K-1) (K = 1: the uniform load), K in 1..kMaxFunctions, each element
  /// in `cells` cells (1..8).
  static LoadBasis hats(int K, int cells = kCellsPerElement);

  /// The point forces (3, NQ) of the coefficients (3, K).
  Eigen::Matrix3Xd point_forces(const Eigen::Matrix3Xd& coefficients) const {
    return coefficients * weights.transpose();
  }
  /// Derivatives w.r.t. [point forces (3 NQ, stacked by point); rest] (the columns of M) to
  /// derivatives w.r.t. [coefficients (3 K); rest].
  Eigen::MatrixXd coefficient_columns(const Eigen::MatrixXd& M) const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_LOAD_BASIS)
CTRFORCE_INLINE LoadBasis LoadBasis::hats(int K, int cells) {
  if (K < 1 || K > kMaxFunctions)
    throw InputError("line load: " + std::to_string(K) + " basis functions: need 1.." + std::to_string(kMaxFunctions));
  if (cells < 1 || cells > 8) throw InputError("line load: " + std::to_string(cells) + " cells per element: need 1..8");
  LoadBasis b;
  const int elements = K == 1 ? 1 : K - 1, m = cells, nq = elements * m;
  const double h = 1.0 / elements, cell = h / m;
  b.weights.setZero(nq, K);
  b.widths.resize(K);
  for (int j = 0; j < K; ++j) {
    b.node_fractions.push_back(K == 1 ? 0.5 : j * h);
    const bool end = K > 1 && (j == 0 || j == K - 1);
    b.widths(j) = K == 1 ? 1.0 : (end ? h / 2 : h);
  }
  for (int p = 0; p < nq; ++p) {
    const double x = (p + 0.5) * cell;
    b.point_fractions.push_back(x);
    if (K == 1) {
      b.weights(p, 0) = cell;
      continue;
    }
    const int e = p / m;  // element [e h, (e + 1) h]: hats e and e + 1 are linear on it
    const double u = (x - e * h) / h;
    b.weights(p, e) = (1.0 - u) * cell / b.widths(e);
    b.weights(p, e + 1) = u * cell / b.widths(e + 1);
  }
  const Eigen::Map<const Eigen::VectorXd> x(b.point_fractions.data(), nq);
  b.centroids = b.weights.transpose() * x;  // the lumped load's first moment: what the model applies
  return b;
}

CTRFORCE_INLINE Eigen::MatrixXd LoadBasis::coefficient_columns(const Eigen::MatrixXd& M) const {
  const Eigen::Index nq = 3 * points(), k = 3 * functions(), rest = M.cols() - nq;
  if (rest < 0) throw InputError("line load: " + std::to_string(M.cols()) + " columns for " + std::to_string(nq));
  Eigen::MatrixXd out(M.rows(), k + rest);
  out.leftCols(k).setZero();
  for (int p = 0; p < points(); ++p)
    for (int j = 0; j < functions(); ++j)
      if (const double w = weights(p, j); w != 0.0) out.middleCols(3 * j, 3) += w * M.middleCols(3 * p, 3);
  out.rightCols(rest) = M.rightCols(rest);
  return out;
}
#endif

}  // namespace ctrforce::pcs
