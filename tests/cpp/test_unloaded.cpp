// The unloaded formulation (cosserat/unloaded.hpp): Newton on UnloadedShooting's residual
// reaches the full residual's roots, its Jacobian is the derivative along the equilibria's
// manifold, and the stability pass without moment parts or integrated tip rotations gives
// the full pass's verdict, margin and base determinant.
#include <cmath>

#include <gtest/gtest.h>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;
using ctrforce::test::tube;

namespace {

struct Case {
  Robot robot;
  Actuation q;
};

// Three tubes with transmissions and tubes ending inside the robot; two tubes ending together
// (a merged end); the paper's Table 2 robot at a large relative rotation.
std::vector<Case> cases() {
  Robot three;
  three.tubes = {tube(1.2e-3, 1.0e-3, 0.15, 0.08, 8.0), tube(1.6e-3, 1.3e-3, 0.10, 0.06, 12.0),
                 tube(2.0e-3, 1.7e-3, 0.06, 0.04, 5.0)};
  Robot two;
  two.tubes = {tube(1.0e-3, 0.8e-3, 0.10, 0.08, 9.0), tube(1.5e-3, 1.2e-3, 0.08, 0.06, 7.0)};
  return {{three, make_q({0.3, -1.1, 2.0}, {0.2, 0.13, 0.08})},
          {two, make_q({2.5, 0.0}, {0.12, 0.12})},
          {paper_table2_robot(), make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06})},
          {paper_table2_robot(), make_q({2.4, -0.3, 0.9}, {0.22, 0.15, 0.07})}};
}

/// Newton from zero at (q, no load) in the full formulation (reduce = false) or the unloaded one.
Eigen::VectorXd newton_root(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q, bool reduce) {
  detail::ShootingSolve solve(model, ws, q);
  solve.shooting().prepare(q, Loads::none(), 1.0, reduce);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(model.unknown_count());
  EXPECT_TRUE(solve.newton(x, false)) << solve.failure;
  return x;
}

/// The stability verdict at scaled unknowns x, from the full pass or the unloaded one.
CosseratStability stability_at(const CosseratModel& model, CosseratWorkspace& ws, const Actuation& q,
                               const Eigen::VectorXd& x, bool reduce) {
  detail::Shooting shooting(model, ws);
  shooting.prepare(q, Loads::none(), 1.0, reduce);
  Eigen::VectorXd r;
  EXPECT_TRUE(shooting.integrate(x, r, nullptr));
  return detail::StabilityPass(model, ws).run();
}

}  // namespace

TEST(Unloaded, NewtonReachesTheFullResidualsRoot) {
  CosseratOptions o;  // tight: the two formulations integrate different states
  o.relative_tolerance = 1e-11;
  o.absolute_tolerance = 1e-13;
  o.residual_tolerance = 1e-9;
  for (const Case& c : cases()) {
    const CosseratModel model(c.robot, o);
    CosseratWorkspace ws(model);
    const Eigen::VectorXd full = newton_root(model, ws, c.q, false);
    const Eigen::VectorXd reduced = newton_root(model, ws, c.q, true);
    EXPECT_LT((full - reduced).lpNorm<Eigen::Infinity>(), 1e-8) << full.transpose() << "\n" << reduced.transpose();
    // On the manifold: no base moment at all.
    EXPECT_EQ(reduced(0), 0.0);
    EXPECT_EQ(reduced(1), 0.0);
    EXPECT_LT(std::abs(reduced.tail(c.robot.tube_count()).sum()), 1e-14);
    // The full residual (every tube's end torsion, the tip moment) vanishes there.
    CosseratSolver solver(c.robot, o);
    const Eigen::VectorXd r = solver.shooting_residual(c.q, Loads::none(), model.from_scaled(reduced));
    EXPECT_LT(r.lpNorm<Eigen::Infinity>(), 1e-8) << r.transpose();
  }
}

TEST(Unloaded, SolverResultsMatchTheFullFormulation) {
  // The public solve (unloaded formulation) against Newton in the full one, at the defaults.
  for (const Case& c : cases()) {
    CosseratSolver solver(c.robot, CosseratOptions{});
    const CosseratResult res = solver.solve(c.q, Loads::none());
    CosseratWorkspace ws(solver.model());
    const Eigen::VectorXd full = newton_root(solver.model(), ws, c.q, false);
    EXPECT_LT((solver.model().to_scaled(res.unknowns) - full).lpNorm<Eigen::Infinity>(),
              10 * solver.options().residual_tolerance);
    EXPECT_LE(res.residual, solver.options().residual_tolerance * c.robot.tube_count());
  }
}

TEST(Unloaded, JacobianIsTheDerivativeAlongTheManifold) {
  // Variations that keep m(0) = 0 (no bending unknowns, torsional moments summing to zero):
  // the Jacobian's action against central differences of the residual.
  CosseratOptions o;
  o.relative_tolerance = 1e-11;
  o.absolute_tolerance = 1e-13;
  for (const Case& c : cases()) {
    const CosseratModel model(c.robot, o);
    CosseratWorkspace ws(model);
    detail::Shooting shooting(model, ws);
    shooting.prepare(c.q, Loads::none(), 1.0);
    const int n = c.robot.tube_count();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n + 2);
    for (int i = 0; i < n; ++i) x(2 + i) = 0.7 * std::sin(1.0 + 2.0 * i);
    x.tail(n).array() -= x.tail(n).mean();
    Eigen::VectorXd r0, rp, rm;
    Eigen::MatrixXd J;
    ASSERT_TRUE(shooting.integrate(x, r0, &J));
    EXPECT_NEAR(r0(2), 0.0, 1e-14) << "m_z(0) = 0 on the manifold";
    for (int k = 0; k + 1 < n; ++k) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(n + 2);
      d(2 + k) = 1.0;
      d(3 + k) = -1.0;
      d(2 + n - 1) += 0.3 * k;
      d(2) -= 0.3 * k;
      const double h = 1e-5;
      ASSERT_TRUE(shooting.residual(x + h * d, rp));
      ASSERT_TRUE(shooting.residual(x - h * d, rm));
      const Eigen::VectorXd fd = (rp - rm) / (2 * h), Jd = J * d;
      EXPECT_LT((Jd - fd).norm(), 1e-6 * (1.0 + fd.norm()))
          << "direction " << k << "\nfields " << Jd.transpose() << "\ndifferences " << fd.transpose();
    }
  }
}

TEST(Unloaded, StabilityPassMatchesTheFullPass) {
  // Stable and unstable equilibria: the Table robots' and the two-tube torsion pair past its
  // bifurcation (psi = pi, lambda = 2: unstable, one conjugate point).
  std::vector<Case> all = cases();
  all.push_back({test::torsion_pair(2.0, 0.1), make_q({kPi, 0}, {0.1, 0.1})});
  all.push_back({test::torsion_pair(1.2, 0.1), make_q({kPi, 0}, {0.1, 0.1})});
  for (const Case& c : all) {
    const CosseratModel model(c.robot, CosseratOptions{});
    CosseratWorkspace ws(model);
    const Eigen::VectorXd x = newton_root(model, ws, c.q, true);
    const CosseratStability full = stability_at(model, ws, c.q, x, false);
    const CosseratStability reduced = stability_at(model, ws, c.q, x, true);
    ASSERT_TRUE(full.computed && reduced.computed);
    EXPECT_EQ(full.stable, reduced.stable);
    EXPECT_EQ(full.conjugate_points, reduced.conjugate_points);
    EXPECT_NEAR(full.margin, reduced.margin, 1e-4);
    EXPECT_NEAR(full.base_determinant, reduced.base_determinant, 1e-4 * std::max(1.0, std::abs(full.base_determinant)));
  }
}

TEST(Unloaded, LoadContinuationStartsFromTheFullJacobian) {
  // A load Newton cannot reach from the cold guess goes through the unloaded solution and the
  // load tangent; the answer matches a warm solve from a nearby loaded solution.
  CosseratSolver solver(paper_table2_robot());
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const Loads heavy = Loads::tip(Eigen::Vector3d(0.0, 0.3, 0.0), q.robot_length());
  const CosseratResult cold = solver.solve(q, heavy);
  const CosseratResult light = solver.solve(q, Loads::tip(Eigen::Vector3d(0.0, 0.25, 0.0), q.robot_length()));
  const CosseratResult warm = solver.solve(q, heavy, light.unknowns);
  EXPECT_LT((cold.tip_position() - warm.tip_position()).norm(), 1e-7);
}
