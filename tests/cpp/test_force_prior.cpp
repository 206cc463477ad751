// The iekf's parts that are closed formulas (estimator/force_prior.hpp, force_process.hpp,
// innovation_gate.hpp): the force prior's weight in the seen and unseen directions, the
// random walk's covariance, the innovation statistic against its direct definition.
#include <gtest/gtest.h>

#include "ctrforce/estimator/force_prior.hpp"
#include "ctrforce/estimator/force_process.hpp"
#include "ctrforce/estimator/innovation_gate.hpp"

using namespace ctrforce;

namespace {

ReducedLinearisation seen_along_x(double information, long id) {
  ReducedLinearisation lin;
  lin.H = Eigen::MatrixXd::Zero(3, 3);
  lin.H(0, 0) = std::sqrt(information);  // the sensors see F_x only
  lin.HtH = lin.H.transpose() * lin.H;
  lin.r = Eigen::Vector3d(0.5, -0.2, 0.1);
  lin.id = id;
  return lin;
}

}  // namespace

TEST(ForcePrior, FullWhereUnseenStationaryWhereSeen) {
  const double s = 0.05, w = 0.02, dt = 0.01, q = w * w * dt;
  ForcePrior prior;
  const ReducedLinearisation lin = seen_along_x(1e6, 1);
  // Before any update: the full prior in every direction.
  EXPECT_LT((prior.weight(s, w, dt, false, lin) - Eigen::Matrix3d::Identity() / (s * s)).norm(), 1e-9);
  const Eigen::MatrixXd W = prior.weight(s, w, dt, true, lin);
  const double held = q / (s * s * (s * s + q));
  EXPECT_NEAR(W(1, 1), 1 / (s * s) + held, 1e-9);  // unseen: full (the ridge holds equivalent force sets)
  EXPECT_NEAR(W(2, 2), 1 / (s * s) + held, 1e-9);
  const double x = 1e6 * s * s / ForcePrior::kSeenScale;  // seen: (1 + x^2)^-2 of full, plus the stationary weight
  EXPECT_NEAR(W(0, 0), 1 / (s * s) / ((1 + x * x) * (1 + x * x)) + held, 1e-12);
  EXPECT_NEAR(W(0, 1), 0.0, 1e-12);
  EXPECT_EQ(prior.weight(0.0, w, dt, true, lin).norm(), 0.0);  // force_prior_std = 0: no prior
}

TEST(ForceProcess, RandomWalkAndConstantVelocityCovariance) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(3, 3);
  propagate_forces(x, P, 3, 0.1, 0.0, 0.5);
  EXPECT_NEAR(P(0, 0), 1.0 + 0.01 * 0.5, 1e-15);
  x = Eigen::VectorXd::Zero(6);
  x.tail(3).setConstant(2.0);  // a rate of 2 N/s
  P = Eigen::MatrixXd::Zero(6, 6);
  propagate_forces(x, P, 3, 0.0, 1.0, 0.1);
  EXPECT_NEAR(x(0), 0.2, 1e-15);
  EXPECT_NEAR(P(0, 0), 0.001 / 3, 1e-15);  // the integrated white rate noise
  EXPECT_NEAR(P(0, 3), 0.01 / 2, 1e-15);
  EXPECT_NEAR(P(3, 3), 0.1, 1e-15);
}

TEST(InnovationGate, TheWoodburyStatisticAndTheScaleThatMakesItPlausible) {
  const ReducedLinearisation lin = seen_along_x(4.0, 1);
  const Eigen::MatrixXd P = Eigen::Matrix3d::Identity() * 0.01;
  const Eigen::MatrixXd P_inv = P.inverse(), ridge = Eigen::Matrix3d::Zero();
  const solver::SpdFactor info(Eigen::MatrixXd(P_inv + lin.HtH));
  const Eigen::MatrixXd S = lin.H * P * lin.H.transpose() + Eigen::Matrix3d::Identity();
  const double direct = lin.r.dot(S.ldlt().solve(lin.r)) / 3;
  const InnovationGate off = InnovationGate::at(lin, P_inv, ridge, info, 0.0);
  EXPECT_NEAR(off.nis, direct, 1e-12);
  EXPECT_EQ(off.scale, 1.0);
  ReducedLinearisation jump = lin;
  jump.r = Eigen::Vector3d(30.0, 0.0, 0.0);  // far outside the prior: the gate widens it
  const InnovationGate g = InnovationGate::at(jump, P_inv, ridge, info, 9.0);
  EXPECT_GT(g.nis, 9.0);
  EXPECT_GT(g.scale, 1.0);
  const Eigen::MatrixXd S2 = jump.H * (P * g.scale) * jump.H.transpose() + Eigen::Matrix3d::Identity();
  EXPECT_LT(jump.r.dot(S2.ldlt().solve(jump.r)) / 3, g.nis);  // more plausible after the scale
}
