// Cosserat model vs analytic references (issue 2, item 5).
#include <atomic>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/simulation/paper.hpp"
#include "ctrforce/simulation/testing.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;
using ctrforce::test::tube;

namespace {

Robot one_tube(double straight, double curved, double kappa) {
  Robot r;
  r.tubes = {tube(1.0e-3, 0.8e-3, straight, curved, kappa)};
  return r;
}

/// Tip of a circular arc of curvature vector (ux, uy, 0) from the origin along +z.
Eigen::Vector3d arc_tip(double ux, double uy, double s) {
  const double k = std::hypot(ux, uy);
  const double ax = ux / k, ay = uy / k;
  return Eigen::Vector3d(ay * (1 - std::cos(k * s)) / k, -ax * (1 - std::cos(k * s)) / k, std::sin(k * s) / k);
}

/// The analytic references run under both SUNDIALS integrators.
class ByIntegrator : public ::testing::TestWithParam<CosseratIntegrator> {};
std::string integrator_name(const ::testing::TestParamInfo<CosseratIntegrator>& info) {
  return info.param == CosseratIntegrator::Adams ? "Adams" : "RungeKutta";
}
const auto kIntegrators = ::testing::Values(CosseratIntegrator::RungeKutta, CosseratIntegrator::Adams);

}  // namespace

TEST_P(ByIntegrator, OneCurvedTubeIsACircularArc) {
  const double kappa = 6.46;
  const Robot r = one_tube(0.10, 0.15, kappa);
  CosseratSolver solver(r, ctrforce::test::tight_options(GetParam()));
  for (double alpha : {0.0, 0.7, kPi / 2}) {
    const double beta = 0.12;  // the curved part (distal 0.15 m) covers the whole exterior
    const CosseratResult res = solver.solve(make_q({alpha}, {beta}), Loads::none());
    ASSERT_TRUE(res.converged());
    for (Eigen::Index k = 0; k < res.s.size(); ++k) {
      const Eigen::Vector3d expect = arc_tip(-kappa * std::sin(alpha), kappa * std::cos(alpha), res.s(k));
      EXPECT_LT((res.position.col(k) - expect).norm(), 1e-9) << "alpha " << alpha << " s " << res.s(k);
    }
  }
  // docs/design.md §1: alpha = 0 bends toward +x, alpha = pi/2 toward +y.
  const auto r0 = solver.solve(make_q({0.0}, {0.12}), Loads::none());
  EXPECT_GT(r0.tip_position().x(), 0.01);
  const auto r90 = solver.solve(make_q({kPi / 2}, {0.12}), Loads::none());
  EXPECT_GT(r90.tip_position().y(), 0.01);
}

TEST(Cosserat, ShapeSamplesIncludeTransitionsAndAreDense) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratSolver solver(r);
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const auto res = solver.solve(q, Loads::none());
  for (double t : transition_points(r, q)) {
    const double d = (res.s.array() - t).abs().minCoeff();
    EXPECT_LT(d, 1e-12) << "transition point " << t << " missing";
  }
  for (Eigen::Index k = 1; k < res.s.size(); ++k) EXPECT_LE(res.s(k) - res.s(k - 1), 1e-3 + 1e-12);
  EXPECT_NEAR(res.s(res.s.size() - 1), 0.2, 1e-15);
}

class Elastica : public ::testing::TestWithParam<std::tuple<double, CosseratIntegrator>> {};

TEST_P(Elastica, CantileverTipMatchesEllipticIntegrals) {
  const double PL2_EI = std::get<0>(GetParam());
  const double L = 0.15;
  const Robot r = one_tube(L, 0.0, 0.0);
  const double EI = r.tubes[0].bending_stiffness();
  const double P = PL2_EI * EI / (L * L);
  CosseratSolver solver(r, ctrforce::test::tight_options(std::get<1>(GetParam())));
  const auto res = solver.solve(make_q({0.3}, {L}), Loads::tip(Eigen::Vector3d(P, 0, 0), L));
  const auto [x, z] = ctrforce::testing::elastica_tip(PL2_EI);
  EXPECT_LT(std::abs(res.tip_position().x() / L - x) / x, 1e-6) << "x/L " << res.tip_position().x() / L << " vs " << x;
  EXPECT_LT(std::abs(res.tip_position().z() / L - z), 1e-6);
  EXPECT_NEAR(res.tip_position().y(), 0.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(PL2overEI, Elastica,
                         ::testing::Combine(::testing::Values(0.5, 1.0, 2.0, 5.0, 10.0), kIntegrators),
                         [](const auto& info) {
                           const int load = static_cast<int>(std::get<0>(info.param) * 10);
                           return "PL2_EI_x10_" + std::to_string(load) +
                                  (std::get<1>(info.param) == CosseratIntegrator::Adams ? "_Adams" : "_RungeKutta");
                         });

TEST_P(ByIntegrator, MidPointForceMatchesSmallDeflectionBeamTheory) {
  const double L = 0.2;
  const Robot r = one_tube(L, 0.0, 0.0);
  const double EI = r.tubes[0].bending_stiffness();
  CosseratOptions o = ctrforce::test::tight_options(GetParam());
  o.residual_tolerance = 1e-13;  // small loads: small moments
  CosseratSolver solver(r, o);
  double previous = 1.0;
  // a = P L^2 / EI; below ~1e-4 the O(a^2) nonlinearity drops under the integration noise.
  for (double a : {1e-1, 1e-2, 1e-3}) {
    const double P = a * EI / (L * L);
    Loads loads;
    loads.point_forces.push_back({L / 2, Eigen::Vector3d(0, P, 0)});
    const auto res = solver.solve(make_q({0.0}, {L}), loads);
    const double linear = 5 * P * L * L * L / (48 * EI);
    const double rel = std::abs(res.tip_position().y() - linear) / linear;
    EXPECT_LT(rel, 2.0 * a * a + 1e-7) << "load " << a;  // geometric nonlinearity is O(a^2)
    EXPECT_LT(rel, previous);
    previous = rel;
  }
  EXPECT_LT(previous, 1e-6);
}

TEST_P(ByIntegrator, TorsionallyRigidLimitIsStiffnessWeightedCurvature) {
  Robot r;
  const double G = 26.31e9 * 1e6;
  r.tubes = {tube(0.515e-3, 0.385e-3, 0.10, 0.15, 6.46, 70e9, G), tube(0.76e-3, 0.55e-3, 0.10, 0.15, 6.2, 70e9, G)};
  CosseratSolver solver(r, ctrforce::test::tight_options(GetParam()));
  const double a1 = 0.3, a2 = 1.9, beta = 0.12;
  const auto res = solver.solve(make_q({a1, a2}, {beta, beta}), Loads::none());
  const double E1 = r.tubes[0].bending_stiffness(), E2 = r.tubes[1].bending_stiffness();
  const double ux = -(E1 * 6.46 * std::sin(a1) + E2 * 6.2 * std::sin(a2)) / (E1 + E2);
  const double uy = (E1 * 6.46 * std::cos(a1) + E2 * 6.2 * std::cos(a2)) / (E1 + E2);
  EXPECT_LT((res.tip_position() - arc_tip(ux, uy, beta)).norm(), 1e-6 * beta);
}

TEST(Cosserat, MomentTorsionInvariantAndBoundaryConditions) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratSolver solver(r);
  const Actuation q = make_q({kPi / 3, kPi / 5, -kPi / 3}, {0.21, 0.14, 0.07});
  Loads loads = Loads::tip(Eigen::Vector3d(0.01, 0.03, -0.01), 0.21);
  loads.point_forces.push_back({0.1, Eigen::Vector3d(-0.02, 0.0, 0.01)});
  loads.distributed_forces.push_back({0.03, 0.15, Eigen::Vector3d(0.0, -0.1, 0.0)});
  const auto res = solver.solve(q, loads);
  ASSERT_TRUE(res.converged());
  EXPECT_LE(res.residual, solver.options().residual_tolerance);
  const double m_max = res.moment_world.colwise().norm().maxCoeff();
  for (Eigen::Index k = 0; k < res.s.size(); ++k) {
    const double mz = (res.rotation[k].transpose() * res.moment_world.col(k)).z();
    double sum = 0;
    for (int i = 0; i < 3; ++i)
      if (!std::isnan(res.torsion(i, k))) sum += r.tubes[i].torsional_stiffness() * res.torsion(i, k);
    EXPECT_LT(std::abs(mz - sum), 100 * solver.options().relative_tolerance * m_max) << "s = " << res.s(k);
  }
  for (int i = 0; i < 3; ++i) {
    Eigen::Index k = 0;
    (res.s.array() - q.beta(i)).abs().minCoeff(&k);
    EXPECT_LT(r.tubes[i].torsional_stiffness() * std::abs(res.torsion(i, k)),
              solver.options().residual_tolerance * r.tubes[0].bending_stiffness())
        << "torsional moment of tube " << i + 1 << " at its tip";
  }
  EXPECT_LT(res.moment_world.col(res.s.size() - 1).norm(),
            2 * solver.options().residual_tolerance * r.tubes[0].bending_stiffness());
  EXPECT_LT((res.force_world.col(0) - Eigen::Vector3d(0.01 - 0.02, 0.03 - 0.012, -0.01 + 0.01)).norm(), 1e-12);
  EXPECT_NEAR(res.position.col(0).norm(), 0.0, 0.0);
}

TEST_P(ByIntegrator, DefaultTolerancesGiveTheDocumentedAccuracy) {
  // BENCHMARKS.md quotes the default solve times with the tip within 1e-7 m of a tight solve;
  // the reference uses the other integrator, so the two SUNDIALS methods check each other.
  const Robot r = ctrforce::test::table2_robot();
  CosseratOptions defaults;
  defaults.integrator = GetParam();
  const CosseratIntegrator other =
      GetParam() == CosseratIntegrator::Adams ? CosseratIntegrator::RungeKutta : CosseratIntegrator::Adams;
  CosseratSolver fast(r, defaults), tight(r, ctrforce::test::tight_options(other));
  for (const Actuation& q :
       {make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06}), make_q({kPi / 3, kPi / 5, -kPi / 3}, {0.21, 0.14, 0.07})}) {
    for (const Loads& l : {Loads::none(), Loads::tip(Eigen::Vector3d(0, 0.02, 0), q.robot_length())}) {
      const auto a = fast.solve(q, l), b = tight.solve(q, l);
      EXPECT_LT((a.tip_position() - b.tip_position()).norm(), 1e-7);
      ASSERT_EQ(a.s.size(), b.s.size());
      double worst = 0.0;  // every backbone sample, i.e. the dense output between steps too
      for (Eigen::Index k = 0; k < a.s.size(); ++k)
        worst = std::max(worst, (a.position.col(k) - b.position.col(k)).norm());
      EXPECT_LT(worst, 2e-7);
    }
  }
}

TEST(Cosserat, RotatingAllAlphaRotatesTheUnloadedShapeAboutZ) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratSolver solver(r);
  const double d = 0.9;
  const auto a = solver.solve(make_q({kPi / 4, 0.3, -0.5}, {0.2, 0.12, 0.06}), Loads::none());
  const auto b = solver.solve(make_q({kPi / 4 + d, 0.3 + d, -0.5 + d}, {0.2, 0.12, 0.06}), Loads::none());
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(d, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ASSERT_EQ(a.s.size(), b.s.size());
  for (Eigen::Index k = 0; k < a.s.size(); ++k)  // independent solves: agree to the solver's accuracy
    EXPECT_LT((Rz * a.position.col(k) - b.position.col(k)).norm(), 1e-7);
}

TEST(Cosserat, WarmStartConvergesToTheSameSolution) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratSolver solver(r);
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const Loads loads = Loads::tip(Eigen::Vector3d(0, 0.02, 0), 0.2);
  const auto cold = solver.solve(q, loads);
  const Actuation q2 = make_q({kPi / 4 + 0.01, 0.005, -0.01}, {0.2005, 0.1205, 0.0602});
  const auto warm = solver.solve(q2, Loads::tip(Eigen::Vector3d(0, 0.02, 0), 0.2005), cold.unknowns);
  CosseratSolver fresh(r);
  const auto ref = fresh.solve(q2, Loads::tip(Eigen::Vector3d(0, 0.02, 0), 0.2005));
  EXPECT_LT((warm.tip_position() - ref.tip_position()).norm(), 1e-8);
  EXPECT_LT(warm.iterations, cold.iterations);
}

TEST(Cosserat, ContinuationRescuesLargeLoads) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratOptions strict;
  strict.max_iterations = 4;  // direct Newton from the straight guess cannot make it in 4
  CosseratSolver solver(r, strict);
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const Loads heavy = Loads::tip(Eigen::Vector3d(0.05, 0.15, 0.0), 0.2);
  const auto res = solver.solve(q, heavy);
  EXPECT_GT(res.continuation_steps, 0);
  CosseratSolver reference(r);
  const auto ref = reference.solve(q, heavy);
  EXPECT_LT((res.tip_position() - ref.tip_position()).norm(), 1e-7);
}

TEST(Cosserat, NonConvergenceRaisesWithResidualAndConfiguration) {
  const Robot r = ctrforce::test::table2_robot();
  CosseratOptions o;
  o.max_iterations = 1;
  o.continuation = false;
  CosseratSolver solver(r, o);
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  try {
    solver.solve(q, Loads::tip(Eigen::Vector3d(0, 0.3, 0), 0.2));
    FAIL() << "expected ConvergenceError";
  } catch (const ConvergenceError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("did not converge: residual"), std::string::npos) << msg;
    EXPECT_NE(msg.find("beta = [0.2, 0.12, 0.06]"), std::string::npos) << msg;
    EXPECT_GT(e.residual(), o.residual_tolerance);
  }
  const auto tried = solver.try_solve(q, Loads::tip(Eigen::Vector3d(0, 0.3, 0), 0.2), Eigen::VectorXd::Zero(5));
  EXPECT_FALSE(tried.converged());
}

TEST(Cosserat, ManyTubesAndPointForcesBetweenTransitions) {
  Robot r;
  double od = 0.5e-3;
  for (int i = 0; i < 6; ++i) {
    r.tubes.push_back(tube(od, od - 0.1e-3, 0.12 - 0.01 * i, 0.06, 5.0 + 0.3 * i));
    od += 0.15e-3;
  }
  CosseratSolver solver(r);
  const Actuation q = make_q({0.1, 0.5, -0.4, 1.0, 2.0, -2.5}, {0.17, 0.15, 0.12, 0.10, 0.07, 0.04});
  Loads loads;
  loads.point_forces.push_back({0.0555, Eigen::Vector3d(0.01, 0.0, 0.0)});
  loads.point_forces.push_back({0.17, Eigen::Vector3d(0.0, 0.01, 0.0)});
  const auto res = solver.solve(q, loads);
  EXPECT_TRUE(res.converged());
  EXPECT_TRUE(res.position.allFinite());
  EXPECT_LT((res.s.array() - 0.0555).abs().minCoeff(), 1e-12);
}

TEST(Cosserat, OptionsValidateNamesTheField) {
  CosseratOptions o;
  o.output_spacing = -1;
  try {
    o.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("output_spacing"), std::string::npos);
  }
}

INSTANTIATE_TEST_SUITE_P(Cosserat, ByIntegrator, kIntegrators, integrator_name);

TEST(Cosserat, ZeroIsAGenuineWarmStart) {
  // Regression: a zero warm start used to be taken for a cold start (the load-moment guess).
  // From zero, the warm path does plain Newton from the straight guess; the cold path starts
  // from the load moment. Both reach the same equilibrium, by different iterations.
  CosseratSolver cold(ctrforce::test::table2_robot()), warm(ctrforce::test::table2_robot());
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const Loads loads = Loads::tip(Eigen::Vector3d(0, 0.05, 0), 0.2);
  const CosseratResult a = cold.solve(q, loads);
  const CosseratResult b = warm.solve(q, loads, Eigen::VectorXd::Zero(warm.unknown_count()));
  EXPECT_LT((a.tip_position() - b.tip_position()).norm(), 1e-7);
  EXPECT_NE(a.iterations, b.iterations);
}

TEST(Cosserat, ConcurrentUseOfOneSolverIsAnError) {
  // Two threads share one solver until the detection has fired at least once and solves have
  // also gone through: an event, not a time. Without the detection there is no error (or a
  // corrupted solve), and the test fails; the bound only stops a run that never overlaps.
  CosseratSolver solver(ctrforce::test::table2_robot());
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  std::atomic<int> errors{0}, done{0};
  auto work = [&] {
    for (int k = 0; k < 20000 && !(errors > 0 && done > 0); ++k) {
      try {
        solver.solve(q, Loads::tip(Eigen::Vector3d(0, 0.001 * (k % 7), 0), 0.2));
        ++done;
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("two threads"), std::string::npos);
        ++errors;
      }
    }
  };
  std::thread t1(work), t2(work);
  t1.join();
  t2.join();
  EXPECT_GT(errors, 0) << "the second thread's use was never detected";
  EXPECT_GT(done, 0);
}

TEST(Cosserat, ShootingJacobianMatchesDifferencesOfTheResidual) {
  // The Jacobi fields' Jacobian against central differences of plain residual passes, at a
  // generic guess and under point, tip and distributed loads (tight tolerances, so that the
  // differences resolve the derivative).
  Robot r;
  r.tubes = {tube(1.2e-3, 1.0e-3, 0.15, 0.08, 8.0), tube(1.6e-3, 1.3e-3, 0.10, 0.06, 12.0),
             tube(2.0e-3, 1.7e-3, 0.06, 0.04, 5.0)};
  CosseratOptions o;
  o.relative_tolerance = 1e-11;
  o.absolute_tolerance = 1e-13;
  const CosseratModel model(r, o);
  CosseratWorkspace ws(model);
  detail::Shooting shooting(model, ws);
  const Actuation q = make_q({0.3, -1.1, 2.0}, {0.2, 0.13, 0.08});
  Loads loads = Loads::tip(Eigen::Vector3d(0.02, -0.01, 0.005), q.robot_length());
  loads.point_forces.push_back({0.09, Eigen::Vector3d(-0.01, 0.015, 0.0)});
  loads.distributed_forces.push_back({0.05, 0.12, Eigen::Vector3d(0.0, 0.05, -0.02)});
  shooting.prepare(q, loads, 1.0);
  Eigen::VectorXd x(model.unknown_count());
  x << 0.8, -1.5, 2.0, -0.7, 0.4;
  Eigen::VectorXd r0, rp, rm;
  Eigen::MatrixXd J;
  ASSERT_TRUE(shooting.integrate(x, r0, &J));
  for (int j = 0; j < x.size(); ++j) {
    const double h = 1e-5;
    ASSERT_TRUE(shooting.residual(x + h * Eigen::VectorXd::Unit(x.size(), j), rp));
    ASSERT_TRUE(shooting.residual(x - h * Eigen::VectorXd::Unit(x.size(), j), rm));
    const Eigen::VectorXd fd = (rp - rm) / (2 * h);
    EXPECT_LT((J.col(j) - fd).norm(), 1e-6 * (1.0 + fd.norm()))
        << "column " << j << "\nfields " << J.col(j).transpose() << "\ndifferences " << fd.transpose();
  }
}

TEST(Cosserat, SectionsTooShortToIntegrateMatchMergedBreaks) {
  // A point force 5e-10 m beyond a tube's end leaves a section too short for the integrator
  // (the explicit Euler step of every pass, the Jacobi fields' included): the same shape,
  // Newton count and stability verdict as with the force at the end itself.
  CosseratSolver solver(paper_table2_robot());
  const Actuation q = make_q({0.4, -0.9, 1.7}, {0.2, 0.12, 0.06});
  auto solve_with_force_at = [&](double s) {
    Loads loads = Loads::tip(Eigen::Vector3d(0.01, -0.02, 0.0), q.robot_length());
    loads.point_forces.push_back({s, Eigen::Vector3d(0.0, 0.03, 0.01)});
    return solver.solve(q, loads);
  };
  const CosseratResult merged = solve_with_force_at(0.12);
  const CosseratResult tiny = solve_with_force_at(0.12 + 5e-10);
  ASSERT_TRUE(merged.converged() && tiny.converged());
  EXPECT_LT((merged.tip_position() - tiny.tip_position()).norm(), 1e-9);
  EXPECT_EQ(merged.stability.stable, tiny.stability.stable);
  EXPECT_NEAR(merged.stability.margin, tiny.stability.margin, 1e-6);
  EXPECT_NEAR(merged.stability.base_determinant / tiny.stability.base_determinant, 1.0, 1e-6);
  EXPECT_EQ(merged.stability.conjugate_points, tiny.stability.conjugate_points);
}
