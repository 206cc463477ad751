// PCS kinematics (paper sec. 3): convergence to Cosserat, PCC limit, fixed point, Jacobians.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/pcs.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;

namespace {
Eigen::Matrix3Xd tip_force(double fx, double fy, double fz) {
  Eigen::Matrix3Xd F(3, 1);
  F << fx, fy, fz;
  return F;
}
double pcs_tip_error(int h, const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::Vector3d& truth) {
  PcsOptions o;
  o.pieces_per_section = h;
  PcsModel m(ctrforce::test::table2_robot(), {1.0}, {1.0}, o);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  return (m.solve(q, F, tau0, false).tip - truth).norm();
}
}  // namespace

TEST(Pcs, ConvergesToCosseratAtSecondOrder) {
  CosseratSolver exact(ctrforce::test::table2_robot(), ctrforce::test::tight_options());
  const Actuation q = make_q({kPi / 3, kPi / 5, -kPi / 3}, {0.21, 0.14, 0.07});
  for (double fy : {0.0, 0.02, 0.05}) {
    const Eigen::Vector3d truth = exact.solve(q, Loads::tip(Eigen::Vector3d(0, fy, 0), 0.21)).tip_position();
    const double e5 = pcs_tip_error(5, q, tip_force(0, fy, 0), truth);
    const double e10 = pcs_tip_error(10, q, tip_force(0, fy, 0), truth);
    const double e20 = pcs_tip_error(20, q, tip_force(0, fy, 0), truth);
    EXPECT_GT(e5 / e10, 3.5) << fy;  // second order: 4x per halving
    EXPECT_GT(e10 / e20, 3.5) << fy;
    EXPECT_LT(e5, 0.005 * q.beta(0)) << "default h within 0.5 % of beta_1";
  }
}

TEST(Pcs, PaperSchemeIsFirstOrder) {
  CosseratSolver exact(ctrforce::test::table2_robot(), ctrforce::test::tight_options());
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  const Eigen::Vector3d truth = exact.solve(q, Loads::tip(Eigen::Vector3d(0, 0.02, 0), 0.2)).tip_position();
  PcsOptions o;
  o.midpoint = false;
  double previous = 0;
  for (int h : {10, 20, 40}) {
    o.pieces_per_section = h;
    PcsModel m(ctrforce::test::table2_robot(), {1.0}, {1.0}, o);
    Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
    const double e = (m.solve(q, tip_force(0, 0.02, 0), tau0, false).tip - truth).norm();
    if (previous > 0) {
      EXPECT_NEAR(previous / e, 2.0, 0.2) << h;
    }
    previous = e;
  }
}

TEST(Pcc, EqualsTorsionallyRigidUnloadedCosserat) {
  Robot r = ctrforce::test::table2_robot();
  for (auto& t : r.tubes) t.shear_modulus *= 1e6;
  CosseratSolver rigid(r, ctrforce::test::tight_options());
  const Actuation q = make_q({kPi / 3, kPi / 5, -kPi / 3}, {0.21, 0.14, 0.07});
  const PcsState pcc = PcsModel(ctrforce::test::table2_robot(), {}, {1.0}).pcc(q);
  EXPECT_LT((pcc.tip - rigid.solve(q, Loads::none()).tip_position()).norm(), 1e-6 * q.beta(0));
  for (Eigen::Index k = 1; k < pcc.s.size(); ++k) EXPECT_LE(pcc.s(k) - pcc.s(k - 1), 1e-3 + 1e-12);
}

TEST(Pcs, FixedPointIsConsistentAndTorsionVanishesAtTubeEnds) {
  PcsModel m(ctrforce::test::table2_robot(), {0.5, 1.0}, {0.5, 1.0});
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  Eigen::Matrix3Xd F(3, 2);
  F << 0.01, 0.0, 0.0, 0.03, 0.0, -0.01;
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  const PcsState st = m.solve(q, F, tau0);
  EXPECT_TRUE(st.converged);
  EXPECT_LT(st.tau_L.lpNorm<Eigen::Infinity>(), 1e-8);
  const PcsState again = m.explicit_pass(q, F, tau0, st.force_points);
  EXPECT_LT((again.force_points - st.force_points).norm(), 1e-9);
  EXPECT_LT((st.sensor_points.col(1) - st.tip).norm(), 1e-15);
}

TEST(Pcs, HeavyLoadsUseNewtonOnTheFixedPoint) {
  PcsModel m(ctrforce::test::table2_robot(), {1.0}, {1.0});
  const Actuation q = make_q({kPi / 4, 0, 0}, {0.2, 0.12, 0.06});
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(3);
  const PcsState st = m.solve(q, tip_force(0, 0.05, 0), tau0);  // plain iteration diverges here
  EXPECT_TRUE(st.converged);
  CosseratSolver exact(ctrforce::test::table2_robot());
  EXPECT_LT((st.tip - exact.solve(q, Loads::tip(Eigen::Vector3d(0, 0.05, 0), 0.2)).tip_position()).norm(), 0.005 * 0.2);
}

TEST(PcsJacobians, MatchFiniteDifferencesOfTheFullModel) {
  PcsModel m(ctrforce::test::table2_robot(), {0.5, 1.0}, {0.6, 1.0});
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  Eigen::Matrix3Xd F(3, 2);
  F << 0.01, -0.005, 0.0, 0.02, 0.0, 0.01;
  Eigen::VectorXd tau0(3);
  tau0 << 0.5, -0.3, 0.2;
  const PcsJacobians J = m.jacobians(q, F, tau0);
  auto out = [&](const Actuation& qq, const Eigen::Matrix3Xd& FF, const Eigen::VectorXd& tt) {
    const PcsState s = m.evaluate(qq, FF, tt);
    Eigen::VectorXd y(3 + 6);
    y << s.tau_L, Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 6);
    return y;
  };
  // Independent check: central differences of the full model (fixed point solved each time).
  auto check = [&](const Eigen::MatrixXd& Jtau, const Eigen::MatrixXd& JP, int cols, auto perturb, double h,
                   const char* name) {
    for (int c = 0; c < cols; ++c) {
      const Eigen::VectorXd d = (perturb(c, h) - perturb(c, -h)) / (2 * h);
      const double scale_tau = std::max(1.0, Jtau.col(c).norm()), scale_P = std::max(1e-3, JP.col(c).norm());
      EXPECT_LT((d.head(3) - Jtau.col(c)).norm(), 1e-4 * scale_tau) << name << " tau column " << c;
      EXPECT_LT((d.tail(6) - JP.col(c)).norm(), 1e-4 * scale_P) << name << " P column " << c;
    }
  };
  check(
      J.J_tauF, J.J_PF, 6,
      [&](int c, double h) {
        Eigen::Matrix3Xd FF = F;
        FF.data()[c] += h;
        return out(q, FF, tau0);
      },
      1e-5, "J_F");
  check(
      J.J_tautau, J.J_Ptau, 3,
      [&](int c, double h) {
        Eigen::VectorXd t = tau0;
        t(c) += h;
        return out(q, F, t);
      },
      1e-5, "J_tau");
  check(
      J.J_tauq, J.J_Pq, 6,
      [&](int c, double h) {
        Eigen::VectorXd qq = q.q();
        qq(c) += (c < 3 ? 1.0 : 0.1) * h;
        return Eigen::VectorXd(out(Actuation::from_q(qq), F, tau0) / (c < 3 ? 1.0 : 0.1));
      },
      1e-5, "J_q");
  EXPECT_EQ(J.Gamma.rows(), 3);
  EXPECT_EQ(J.Gamma.cols(), 6);
}

TEST(PcsJacobians, ForwardDifferencesAgreeWithCentralAwayFromKinks) {
  // The observer's variant. Sensors off the tube ends: a sensor exactly at beta_2 is a kink in
  // beta_2 where one-sided derivatives differ.
  PcsModel m(ctrforce::test::table2_robot(), {0.5, 1.0}, {0.65, 1.0});
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  Eigen::Matrix3Xd F(3, 2);
  F << 0.01, -0.005, 0.0, 0.02, 0.0, 0.01;
  const Eigen::Vector3d tau0(0.5, -0.3, 0.2);
  const PcsJacobians J = m.jacobians(q, F, tau0), Jf = m.jacobians(q, F, tau0, true, false);
  for (const auto& [a, b] : {std::pair{&J.J_tauF, &Jf.J_tauF},
                             {&J.J_tautau, &Jf.J_tautau},
                             {&J.J_tauq, &Jf.J_tauq},
                             {&J.J_PF, &Jf.J_PF},
                             {&J.J_Ptau, &Jf.J_Ptau},
                             {&J.J_Pq, &Jf.J_Pq},
                             {&J.J_forcepoints_F, &Jf.J_forcepoints_F},
                             {&J.J_forcepoints_q, &Jf.J_forcepoints_q}})
    EXPECT_LT((*a - *b).norm(), 1e-4 * std::max(1.0, a->norm())) << *a << "\n---\n" << *b;
}

TEST(PcsJacobians, GammaAndForcePointJacobiansMatchIndependentDifferences) {
  // Gamma = chi_P (I - xi_P)^{-1} against the test's own central differences of the explicit
  // sweep, and the force-point Jacobians against differences of the full model. References
  // start as NaN so that a column the test forgets to fill fails.
  PcsModel m(ctrforce::test::table2_robot(), {0.5, 1.0}, {0.6, 1.0});
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  Eigen::Matrix3Xd F(3, 2);
  F << 0.01, -0.005, 0.0, 0.02, 0.0, 0.01;
  const Eigen::Vector3d tau0(0.5, -0.3, 0.2);
  const PcsJacobians J = m.jacobians(q, F, tau0);
  const Eigen::Matrix3Xd P = m.evaluate(q, F, tau0).force_points;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd chi_P = Eigen::MatrixXd::Constant(3, 6, nan), xi_P = Eigen::MatrixXd::Constant(6, 6, nan);
  const double h = 1e-7;
  for (int c = 0; c < 6; ++c) {
    Eigen::Matrix3Xd Pp = P, Pm = P;
    Pp.data()[c] += h;
    Pm.data()[c] -= h;
    const PcsState sp = m.explicit_pass(q, F, tau0, Pp), sm = m.explicit_pass(q, F, tau0, Pm);
    chi_P.col(c) = (sp.tau_L - sm.tau_L) / (2 * h);
    xi_P.col(c) =
        Eigen::Map<const Eigen::VectorXd>(Eigen::Matrix3Xd(sp.force_points - sm.force_points).data(), 6) / (2 * h);
  }
  const Eigen::MatrixXd Gamma = chi_P * (Eigen::MatrixXd::Identity(6, 6) - xi_P).inverse();
  ASSERT_TRUE(Gamma.allFinite());
  EXPECT_LT((J.Gamma - Gamma).norm(), 1e-5 * std::max(1.0, Gamma.norm())) << J.Gamma << "\n---\n" << Gamma;

  auto points = [&](const Actuation& qq, const Eigen::Matrix3Xd& FF, const Eigen::VectorXd& tt) {
    const Eigen::Matrix3Xd p = m.evaluate(qq, FF, tt).force_points;
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(p.data(), 6));
  };
  auto check = [&](const Eigen::MatrixXd& Jp, int cols, auto perturbed, double step, const char* name) {
    Eigen::MatrixXd D = Eigen::MatrixXd::Constant(6, cols, nan);
    for (int c = 0; c < cols; ++c) D.col(c) = (perturbed(c, step) - perturbed(c, -step)) / (2 * step);
    ASSERT_TRUE(D.allFinite());
    EXPECT_LT((Jp - D).norm(), 1e-4 * std::max(1e-3, D.norm())) << name << "\n" << Jp << "\n---\n" << D;
  };
  check(
      J.J_forcepoints_F, 6,
      [&](int c, double s) {
        Eigen::Matrix3Xd FF = F;
        FF.data()[c] += s;
        return points(q, FF, tau0);
      },
      1e-5, "J_forcepoints_F");
  check(
      J.J_forcepoints_tau, 3,
      [&](int c, double s) {
        Eigen::VectorXd t = tau0;
        t(c) += s;
        return points(q, F, t);
      },
      1e-5, "J_forcepoints_tau");
  check(
      J.J_forcepoints_q, 6,
      [&](int c, double s) {
        Eigen::VectorXd qq = q.q();
        qq(c) += (c < 3 ? 1.0 : 0.1) * s;
        return Eigen::VectorXd(points(Actuation::from_q(qq), F, tau0) / (c < 3 ? 1.0 : 0.1));
      },
      1e-5, "J_forcepoints_q");
}
