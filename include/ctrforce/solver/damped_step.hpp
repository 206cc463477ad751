// ctrforce — a Gauss-Newton step held inside a box by Levenberg-Marquardt damping.
//
// The step of the quadratic model  g^T dx + dx^T A dx / 2  with |dx_i| <= radius on its leading
// `head` entries: dx(mu) = -(A + mu I)^-1 g with the smallest damping mu >= 0 that keeps it in
// the box. Scaling the undamped step down instead keeps its direction, and where the data barely
// determine a direction (the axial force of one tip sensor, at a small tracker noise) that
// direction dominates the undamped step: the scaled step then moves almost only along it, and a
// few iterations walk the estimate onto another equilibrium branch. Damping shortens the
// directions of small curvature first and lets the well-determined ones move the whole way.
#pragma once

#include <cmath>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"

namespace ctrforce::solver {

class DampedStep {
 public:
  /// Bisection steps on log(mu): each one halves the log-interval, so 60 resolve mu to well
  /// below a percent over the 1e-12 .. 1 range of its start.
  static constexpr int kBisections = 60;

  /// The damped step for A (symmetric positive definite, n x n) and the gradient g (n); the
  /// undamped step -A^-1 g where it fits. Eigen's symmetric eigensolver once, then every trial
  /// mu is a product with the eigenvectors.
  CTRFORCE_INLINE Eigen::VectorXd operator()(const Eigen::MatrixXd& A, const Eigen::VectorXd& g, Eigen::Index head,
                                             double radius);

  /// The damping of the last step (0: the undamped step fitted).
  double mu() const { return mu_; }

 private:
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_;
  Eigen::VectorXd c_;
  double mu_ = 0.0;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SOLVER_DAMPED_STEP)
CTRFORCE_INLINE Eigen::VectorXd DampedStep::operator()(const Eigen::MatrixXd& A, const Eigen::VectorXd& g,
                                                       Eigen::Index head, double radius) {
  eig_.compute(A);
  const Eigen::VectorXd& lambda = eig_.eigenvalues();
  c_ = eig_.eigenvectors().transpose() * g;
  auto step = [&](double mu) -> Eigen::VectorXd {
    return -(eig_.eigenvectors() * (c_.array() / (lambda.array().max(0.0) + mu)).matrix());
  };
  auto inside = [&](const Eigen::VectorXd& dx) { return dx.head(head).lpNorm<Eigen::Infinity>() <= radius; };
  mu_ = 0.0;
  if (lambda.minCoeff() > 0.0) {
    Eigen::VectorXd dx = step(0.0);
    if (inside(dx)) return dx;
  }
  // |dx(mu)|_inf <= |dx(mu)|_2 <= |g|_2 / mu: hi is inside; lo (a tiny fraction of the largest
  // curvature) is outside unless the undamped step nearly fits, which then costs nothing.
  double hi = std::log(std::max(g.norm() / radius, 1e-300));
  double lo = std::log(std::max(1e-12 * lambda.cwiseAbs().maxCoeff(), 1e-300));
  if (!(lo < hi)) lo = hi - 30.0;
  for (int k = 0; k < kBisections && hi - lo > 1e-3; ++k) {
    const double mid = 0.5 * (lo + hi);
    (inside(step(std::exp(mid))) ? hi : lo) = mid;
  }
  mu_ = std::exp(hi);
  return step(mu_);
}
#endif  // CTRFORCE_DEFINE_SOLVER_DAMPED_STEP

}  // namespace ctrforce::solver
