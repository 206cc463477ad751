#include <gtest/gtest.h>

#include "ctrforce/estimator/lyapunov.hpp"

using namespace ctrforce;

TEST(Lyapunov, KnownScalarAndDiagonalSolutions) {
  Eigen::MatrixXd A(1, 1), Q(1, 1);
  A << -2.0;
  Q << -4.0;
  EXPECT_NEAR(solve_lyapunov(A, Q).X(0, 0), 1.0, 1e-15);  // -2x - 2x = -4
  Eigen::MatrixXd D = Eigen::Vector3d(-1, -2, -5).asDiagonal();
  Eigen::MatrixXd Qd = Eigen::MatrixXd::Ones(3, 3);
  const auto X = solve_lyapunov(D, Qd).X;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(X(i, j), 1.0 / (D(i, i) + D(j, j)), 1e-14);
}

TEST(Lyapunov, ResidualOnRandomMatricesWithComplexEigenvalues) {
  std::srand(7);
  for (int n : {2, 5, 12, 40}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) - 3.0 * Eigen::MatrixXd::Identity(n, n);
    Eigen::MatrixXd B = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd Q = B + B.transpose();
    const auto r = solve_lyapunov(A, Q);
    EXPECT_LT(r.residual, 1e-12) << n;
    EXPECT_LT((r.X - r.X.transpose()).norm(), 1e-10 * r.X.norm());
    if (n <= 12) {  // independent check: the n^2 x n^2 Kronecker system
      Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n * n, n * n);
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          K.block(j * n, i * n, n, n) =
              A(i, j) * I + (i == j ? Eigen::MatrixXd(A.transpose()) : Eigen::MatrixXd::Zero(n, n));
      const Eigen::VectorXd x = K.fullPivLu().solve(Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n));
      EXPECT_LT((Eigen::Map<const Eigen::MatrixXd>(x.data(), n, n) - r.X).norm(), 1e-10 * r.X.norm());
    }
  }
}

TEST(Lyapunov, SingularEquationIsReported) {
  Eigen::MatrixXd A(2, 2);
  A << 1, 0, 0, -1;  // 1 + (-1) = 0
  EXPECT_THROW(solve_lyapunov(A, Eigen::MatrixXd::Identity(2, 2)), InputError);
}

TEST(ObserverGain, EigenvaluesOfAminusLCLieLeftOfMinusTheta) {
  std::srand(3);
  const int n = 8, p = 4;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd C = Eigen::MatrixXd::Random(p, n);
  const double min_re = A.eigenvalues().real().minCoeff();
  for (double theta : {std::max(0.5, -min_re + 0.1), 5.0, 40.0}) {
    const auto g = observer_gain(A, C, theta);
    const Eigen::VectorXcd eig = (A - g.L * C).eigenvalues();
    EXPECT_LE(eig.real().maxCoeff(), -theta * (1 - 1e-8)) << theta;
    EXPECT_LT(g.lyapunov_residual, 1e-10);
  }
}

TEST(ObserverGain, UnobservablePairIsRejected) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  Eigen::MatrixXd C(1, 2);
  C << 1, 0;  // second state invisible and A couples nothing
  EXPECT_THROW(observer_gain(A, C, 1.0), InputError);
}
