// The solver kit: Newton (with and without Broyden), continuation, finite differences, the
// Cholesky factor, the damped (trust-region) step.
#include <cmath>
#include <utility>

#include <gtest/gtest.h>

#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/damped_step.hpp"
#include "ctrforce/solver/newton.hpp"
#include "ctrforce/solver/num_diff.hpp"
#include "ctrforce/solver/spd_factor.hpp"

using namespace ctrforce;
using namespace ctrforce::solver;

namespace {

// Powell's badly scaled system, a classic Newton test (More, Garbow & Hillstrom 1981).
bool powell(const Eigen::VectorXd& x, Eigen::VectorXd& r) {  // r comes sized by the solver
  r << 1e4 * x(0) * x(1) - 1, std::exp(-x(0)) + std::exp(-x(1)) - 1.0001;
  return true;
}
bool powell_jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
  powell(x, r);
  J.resize(2, 2);
  J << 1e4 * x(1), 1e4 * x(0), -std::exp(-x(0)), -std::exp(-x(1));
  return true;
}

TEST(Newton, SolvesPowellsBadlyScaledSystem) {
  Eigen::VectorXd x(2);
  x << 0.0, 1.0;
  NewtonOptions o;
  o.residual_tolerance = 1e-12;
  o.max_iterations = 200;
  const NewtonSummary s = newton_solve(powell, powell_jacobian, x, o);
  ASSERT_TRUE(s.converged()) << s.message;
  EXPECT_NEAR(x(0), 1.098159e-5, 1e-10);
  EXPECT_NEAR(x(1), 9.106146, 1e-5);
  EXPECT_EQ(s.residual_history.front(), norm_of(Eigen::Vector2d(-1, std::exp(-1.0) - 0.0001), Norm::Infinity));
  EXPECT_LE(s.residual, 1e-12);
  for (std::size_t k = 1; k < s.residual_history.size(); ++k)  // Armijo: monotone
    EXPECT_LT(s.residual_history[k], s.residual_history[k - 1]);
}

TEST(Newton, BroydenNeedsFewerJacobiansAndReusesTheCache) {
  auto r = [](const Eigen::VectorXd& x, Eigen::VectorXd& out) {
    out << x(0) * x(0) + x(1) - 2.0, x(1) * x(1) * x(1) + x(2) - 1.5, std::sin(x(2)) + x(0) - 1.2;
    return true;
  };
  auto J = forward_difference_jacobian(r, 1e-8, 1e-8);
  NewtonOptions plain;
  plain.residual_tolerance = 1e-12;
  NewtonOptions quasi = plain;
  quasi.broyden = true;
  Eigen::VectorXd x0 = Eigen::Vector3d(1.0, 1.0, 0.2), x1 = x0, x2 = x0;
  const NewtonSummary a = newton_solve(r, J, x1, plain);
  JacobianCache cache;
  const NewtonSummary b = newton_solve(r, J, x2, quasi, &cache);
  ASSERT_TRUE(a.converged() && b.converged());
  EXPECT_LT((x1 - x2).norm(), 1e-9);
  EXPECT_LT(b.jacobian_evaluations, a.jacobian_evaluations);
  EXPECT_TRUE(cache.valid);
  Eigen::VectorXd x3 = x2 + Eigen::Vector3d::Constant(1e-4);  // warm: no Jacobian needed
  const NewtonSummary c = newton_solve(r, J, x3, quasi, &cache, true);
  EXPECT_TRUE(c.converged());
  EXPECT_EQ(c.jacobian_evaluations, 0);
}

TEST(Newton, SaysWhyItStopped) {
  auto no_root = [](const Eigen::VectorXd& x, Eigen::VectorXd& r) {
    r(0) = x(0) * x(0) + 1.0;
    return true;
  };
  Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.5);
  const NewtonSummary s = newton_solve(no_root, forward_difference_jacobian(no_root, 1e-7, 1e-7), x, NewtonOptions{});
  EXPECT_FALSE(s.converged());
  EXPECT_NE(s.message.find("at residual"), std::string::npos) << s.message;
  auto fails = [](const Eigen::VectorXd&, Eigen::VectorXd&) { return false; };
  const NewtonSummary f = newton_solve(fails, forward_difference_jacobian(fails, 1e-7, 1e-7), x, NewtonOptions{});
  EXPECT_EQ(f.termination, NewtonTermination::EvaluationFailed);
  NewtonOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(bad.validate(), InputError);
}

TEST(Newton, TrustRadiusBoundsEveryStep) {
  auto lin = [](const Eigen::VectorXd& x, Eigen::VectorXd& r) {
    r << x(0) - 10.0, x(1) + 10.0;
    return true;
  };
  NewtonOptions o;
  o.max_step = 1.0;
  o.max_iterations = 50;
  Eigen::VectorXd x = Eigen::Vector2d::Zero();
  const NewtonSummary s = newton_solve(lin, forward_difference_jacobian(lin, 1e-8, 1e-8), x, o);
  ASSERT_TRUE(s.converged());
  EXPECT_GE(s.iterations, 10);  // 10 at most 1 long steps
}

TEST(Continuation, FollowsAFoldFreeBranchAndReportsALimitPoint) {
  // x^3 + x = 2 lambda + 0.5 x0 ... solved by Newton per lambda from the predictor.
  auto solve_at = [](double lambda, Eigen::VectorXd& x) {
    auto r = [lambda](const Eigen::VectorXd& y, Eigen::VectorXd& out) {
      out(0) = y(0) * y(0) * y(0) + y(0) - 10.0 * lambda;
      return true;
    };
    NewtonOptions o;
    o.max_iterations = 3;  // too few from far away: continuation must carry it
    return newton_solve(r, forward_difference_jacobian(r, 1e-8, 1e-8), x, o).converged();
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(1);
  ContinuationOptions co;
  const ContinuationSummary s = continuation(solve_at, x, co);
  ASSERT_TRUE(s.converged) << s.message;
  EXPECT_NEAR(x(0) * x(0) * x(0) + x(0), 10.0, 1e-8);
  EXPECT_GT(s.steps, 1);
  // A fold: x^2 = 1 - 2 lambda has no real root past lambda = 0.5.
  auto fold = [](double lambda, Eigen::VectorXd& y) {
    if (1 - 2 * lambda < 0) return false;
    y(0) = std::sqrt(1 - 2 * lambda);
    return true;
  };
  Eigen::VectorXd y = Eigen::VectorXd::Ones(1);
  const ContinuationSummary f = continuation(fold, y, co);
  EXPECT_FALSE(f.converged);
  EXPECT_NEAR(f.parameter, 0.5, 0.01);
  EXPECT_NE(f.message.find("limit point"), std::string::npos) << f.message;
  EXPECT_EQ(y(0), 1.0);  // unchanged on failure
}

TEST(NumDiff, CentralIsSecondOrderAndForwardFirst) {
  auto f = [](const Eigen::VectorXd& x) { return Eigen::Vector2d(std::sin(x(0)) * x(1), std::exp(x(1))); };
  const Eigen::Vector2d x(0.3, 0.8);
  Eigen::Matrix2d exact;
  exact << std::cos(0.3) * 0.8, std::sin(0.3), 0.0, std::exp(0.8);
  NumDiffOptions c, fw;
  fw.scheme = DifferenceScheme::Forward;
  for (double h : {1e-3, 1e-4}) {
    c.relative_step = c.absolute_step = fw.relative_step = fw.absolute_step = h;
    const double ec = (numerical_jacobian(f, x, c) - exact).norm(), ef = (numerical_jacobian(f, x, fw) - exact).norm();
    EXPECT_LT(ec, 2 * h * h);
    EXPECT_LT(ef, 2 * h);
    EXPECT_GT(ef, 0.05 * h);  // really first order
  }
  const Eigen::VectorXd steps = Eigen::Vector2d(1e-6, 1e-5);
  EXPECT_LT((numerical_jacobian(f, x, c, &steps) - exact).norm(), 1e-8);
}

}  // namespace

TEST(SpdFactor, InverseAndSolveMatchTheDenseSolveAndTheInverseIsExactlySymmetric) {
  // Sizes around the column block (32), the LAPACK threshold (24), its recursion's leaves (16) and the estimator's 150
  // states; spread-out spectra as the Kalman information matrix has (well and barely observed
  // force directions). One factor object is reused across sizes, as the estimator reuses its.
  std::srand(7);
  ctrforce::solver::SpdFactor factor;
  Eigen::MatrixXd inv;
  for (const Eigen::Index n : {1, 2, 5, 16, 17, 23, 24, 25, 31, 32, 33, 64, 100, 150, 100}) {
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Random(n, n).householderQr().householderQ();
    Eigen::VectorXd spectrum(n);
    for (Eigen::Index i = 0; i < n; ++i)
      spectrum(i) = std::pow(10.0, 6.0 * static_cast<double>(i) / std::max<Eigen::Index>(1, n - 1) - 2.0);
    Eigen::MatrixXd A = Q * spectrum.asDiagonal() * Q.transpose();
    A.triangularView<Eigen::StrictlyUpper>().setConstant(1e300);  // only the lower triangle is read
    ASSERT_TRUE(factor.compute(A)) << n;
    A.triangularView<Eigen::StrictlyUpper>() = A.transpose();
    const Eigen::LLT<Eigen::MatrixXd> llt(A);
    const Eigen::MatrixXd reference = llt.solve(Eigen::MatrixXd::Identity(n, n));
    factor.inverse(inv);
    EXPECT_EQ((inv - inv.transpose()).norm(), 0.0) << n;
    // Both are backward stable: they agree to the condition number (1e6) times the rounding.
    EXPECT_LT((inv - reference).norm(), 1e-9 * reference.norm()) << n;
    EXPECT_LT((A * inv - Eigen::MatrixXd::Identity(n, n)).norm(), 1e-8) << n;
    const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    EXPECT_LT((factor.solve(b) - llt.solve(b)).norm(), 1e-9 * llt.solve(b).norm()) << n;
    // Eigen's path, which builds without LAPACK take at every size, agrees too.
    ctrforce::solver::SpdFactor eigen_only(A, ctrforce::solver::SpdFactor::Backend::eigen);
    ASSERT_TRUE(eigen_only.ok()) << n;
    const Eigen::MatrixXd inv_eigen = eigen_only.inverse();
    EXPECT_EQ((inv_eigen - inv_eigen.transpose()).norm(), 0.0) << n;
    EXPECT_LT((inv_eigen - reference).norm(), 1e-9 * reference.norm()) << n;
    EXPECT_LT((eigen_only.solve(b) - llt.solve(b)).norm(), 1e-9 * llt.solve(b).norm()) << n;
    // The storage-taking pair gives the same bits.
    Eigen::MatrixXd storage = A, taken;
    ctrforce::solver::SpdFactor consumed;
    ASSERT_TRUE(consumed.compute_in_place(storage)) << n;
    consumed.take_inverse(taken);
    EXPECT_EQ((taken - inv).norm(), 0.0) << n;
    EXPECT_FALSE(consumed.ok()) << n;
  }
}

TEST(SpdFactor, SaysWhenTheMatrixIsNotPositiveDefinite) {
  using Backend = ctrforce::solver::SpdFactor::Backend;
  for (const auto& [n, backend] : {std::pair{3, Backend::automatic}, std::pair{150, Backend::automatic},
                                   std::pair{150, Backend::eigen}}) {  // (in LAPACK builds) both paths
    Eigen::MatrixXd A = Eigen::MatrixXd::Identity(n, n);
    A(n - 1, n - 1) = -1e-3;
    ctrforce::solver::SpdFactor factor(backend);
    EXPECT_FALSE(factor.compute(A)) << n;
    EXPECT_FALSE(factor.ok()) << n;
    A(n - 1, n - 1) = 2.0;
    EXPECT_TRUE(factor.compute(A)) << n;
    EXPECT_NEAR(factor.inverse()(n - 1, n - 1), 0.5, 1e-15) << n;
  }
}

TEST(DampedStep, TheUndampedStepWhereItFits) {
  Eigen::MatrixXd A(2, 2);
  A << 4, 1, 1, 3;
  const Eigen::Vector2d g(0.1, -0.2);
  DampedStep damped;
  const Eigen::VectorXd dx = damped(A, g, 2, 1.0);
  EXPECT_LT((dx + A.ldlt().solve(g)).norm(), 1e-14);
  EXPECT_EQ(damped.mu(), 0.0);
}

// One direction the data determine (curvature 1e6) and one they barely see (1): the
// Gauss-Newton step is (0.01, 10). Scaled into a 0.05 box it would move the first by 5e-5, a
// two-hundredth of the way; damped, the first moves nearly the whole way and only the second
// is held at the box, on the Levenberg-Marquardt path (A + mu I) dx = -g.
TEST(DampedStep, ShortensTheWeakDirectionFirstAndStaysOnTheBox) {
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(0.3).toRotationMatrix();  // not axis-aligned
  const Eigen::MatrixXd A = R * Eigen::Vector2d(1e6, 1.0).asDiagonal() * R.transpose();
  const Eigen::VectorXd gn = R * Eigen::Vector2d(0.01, 10.0);
  const Eigen::VectorXd g = -(A * gn);
  DampedStep damped;
  const double radius = 0.05;
  const Eigen::VectorXd dx = damped(A, g, 2, radius);
  EXPECT_LE(dx.lpNorm<Eigen::Infinity>(), radius * (1 + 1e-12));
  EXPECT_GT(dx.lpNorm<Eigen::Infinity>(), 0.99 * radius);  // the largest step that fits
  const Eigen::Vector2d along = R.transpose() * dx;        // in the curvature directions
  EXPECT_GT(along(0), 0.0099);                             // the seen direction: > 99 % of the way
  EXPECT_LT(std::abs(along(1)), 0.06);
  EXPECT_LT(((A + damped.mu() * Eigen::MatrixXd::Identity(2, 2)) * dx + g).norm(), 1e-9 * g.norm());
}

TEST(DampedStep, TheBoxBindsOnlyTheLeadingEntries) {
  const Eigen::MatrixXd A = Eigen::Vector3d(1.0, 1.0, 1e-3).asDiagonal();
  const Eigen::Vector3d g(-1.0, -0.01, -1.0);  // undamped step (1, 0.01, 1000)
  DampedStep damped;
  const Eigen::VectorXd dx = damped(A, g, 2, 0.1);
  EXPECT_LE(dx.head(2).lpNorm<Eigen::Infinity>(), 0.1 * (1 + 1e-12));
  EXPECT_GT(dx(0), 0.099);
  EXPECT_GT(dx(2), dx(0));  // the trailing entry is not boxed: it keeps more of its step
}
