// One battery of checks over every shape model (Cosserat, PCS, PCC): analytic arcs, the
// torsionally rigid limit, the elastica, completeness of the result, cross-model agreement.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "ctrforce/simulation/shape.hpp"
#include "ctrforce/simulation/testing.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;
using ctrforce::test::tube;

namespace {

class ShapeBattery : public ::testing::TestWithParam<ShapeModelKind> {
 protected:
  ShapeModelKind kind() const { return GetParam(); }
  bool takes_loads() const { return kind() != ShapeModelKind::Pcc; }
  ShapeOptions tight() const {
    ShapeOptions o;
    o.cosserat = ctrforce::test::tight_options();
    o.pcs.pieces_per_section = 200;
    return o;
  }
  /// Tolerance of a model on a smooth reference, relative to the robot length.
  double tolerance() const { return kind() == ShapeModelKind::Cosserat ? 1e-8 : 1e-6; }
};

Robot one_tube(double straight, double curved, double kappa) {
  Robot r;
  r.tubes = {tube(0.9e-3, 0.7e-3, straight, curved, kappa)};
  return r;
}

TEST_P(ShapeBattery, OneCurvedTubeIsACircularArcWithItsTangentFrame) {
  const double kappa = 8.0, alpha = 0.7, L = 0.12;
  const ShapeResult r = compute_shape(kind(), one_tube(0.0, L, kappa), make_q({alpha}, {L}), {}, tight());
  ASSERT_TRUE(r.converged) << r.message;
  ASSERT_EQ(r.positions.cols(), r.s.size());
  ASSERT_EQ(static_cast<Eigen::Index>(r.rotations.size()), r.s.size());
  for (Eigen::Index k = 0; k < r.s.size(); ++k) {
    const double s = r.s(k);
    EXPECT_LT((r.positions.col(k) - ctrforce::testing::circular_arc(kappa, alpha, s)).norm(), tolerance() * L)
        << "s = " << s;
    const Eigen::Vector3d tangent(std::cos(alpha) * std::sin(kappa * s), std::sin(alpha) * std::sin(kappa * s),
                                  std::cos(kappa * s));
    EXPECT_LT((r.rotations[k].col(2) - tangent).norm(), 1e-6) << "tangent at s = " << s;
    EXPECT_LT((r.rotations[k].transpose() * r.rotations[k] - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  }
  EXPECT_LT((r.tip - ctrforce::testing::circular_arc(kappa, alpha, L)).norm(), tolerance() * L);
}

TEST_P(ShapeBattery, TorsionallyRigidLimitIsTheStiffnessWeightedArc) {
  // Two fully overlapping curved tubes that cannot twist: one arc with the stiffness-weighted
  // curvature vector (docs/design.md §1: material precurvature [0, k, 0] bends toward [cos a, sin a]).
  Robot r;
  r.tubes = {tube(0.5e-3, 0.4e-3, 0.0, 0.1, 10.0, 70e9, 1e16), tube(0.9e-3, 0.6e-3, 0.0, 0.1, 6.0, 70e9, 1e16)};
  const double a1 = 0.4, a2 = -0.9, L = 0.1;
  const double EI1 = r.tubes[0].bending_stiffness(), EI2 = r.tubes[1].bending_stiffness();
  const Eigen::Vector2d u = (EI1 * 10.0 * Eigen::Vector2d(-std::sin(a1), std::cos(a1)) +
                             EI2 * 6.0 * Eigen::Vector2d(-std::sin(a2), std::cos(a2))) /
                            (EI1 + EI2);
  const ShapeResult res = compute_shape(kind(), r, make_q({a1, a2}, {L, L}), {}, tight());
  ASSERT_TRUE(res.converged) << res.message;
  const Eigen::Vector3d expected = ctrforce::testing::circular_arc(u.norm(), std::atan2(-u.x(), u.y()), L);
  EXPECT_LT((res.tip - expected).norm(), 1e-6 * L) << res.tip.transpose() << " vs " << expected.transpose();
}

TEST_P(ShapeBattery, CantileverTipMatchesTheElastica) {
  if (!takes_loads()) GTEST_SKIP() << "the PCC baseline takes no loads";
  const double L = 0.15, alpha = 2.0;
  const Robot r = one_tube(L, 0.0, 0.0);
  const double P = alpha * r.tubes[0].bending_stiffness() / (L * L);
  const ShapeResult res =
      compute_shape(kind(), r, make_q({0.0}, {L}), Loads::tip(Eigen::Vector3d(P, 0, 0), L), tight());
  ASSERT_TRUE(res.converged) << res.message;
  const auto [x, z] = ctrforce::testing::elastica_tip(alpha);
  const double tol = kind() == ShapeModelKind::Cosserat ? 1e-7 : 1e-4;
  EXPECT_NEAR(res.tip.x() / L, x, tol);
  EXPECT_NEAR(res.tip.z() / L, z, tol);
  EXPECT_NEAR(res.tip.y(), 0.0, 1e-12);
}

TEST_P(ShapeBattery, LoadsAreRefusedOnlyWhereTheModelHasNone) {
  const Robot r = ctrforce::testing::paper_table2_robot();
  const Actuation q = ctrforce::testing::paper_path(0.3);
  const Loads tip = Loads::tip(Eigen::Vector3d(0, 0.02, 0), q.robot_length());
  if (takes_loads())
    EXPECT_TRUE(compute_shape(kind(), r, q, tip).converged);
  else
    EXPECT_THROW(compute_shape(kind(), r, q, tip), InputError);
  Loads distributed;
  distributed.distributed_forces.push_back({0.0, q.robot_length(), Eigen::Vector3d(0, 0.1, 0)});
  if (kind() == ShapeModelKind::Cosserat)
    EXPECT_TRUE(compute_shape(kind(), r, q, distributed).converged);
  else
    EXPECT_THROW(compute_shape(kind(), r, q, distributed), InputError);
}

TEST_P(ShapeBattery, ResultIsCompleteAndDense) {
  const Robot r = ctrforce::testing::paper_table2_robot();
  const Actuation q = ctrforce::testing::paper_path(0.6);
  ShapeResult res;
  res.tip.setConstant(std::numeric_limits<double>::quiet_NaN());  // pre-filled: must be overwritten
  res.residual = std::numeric_limits<double>::quiet_NaN();
  res = compute_shape(kind(), r, q);
  ASSERT_TRUE(res.converged);
  EXPECT_EQ(res.model, kind());
  ASSERT_GT(res.s.size(), 2);
  EXPECT_EQ(res.s(0), 0.0);
  EXPECT_NEAR(res.s(res.s.size() - 1), q.robot_length(), 1e-15);
  for (Eigen::Index k = 1; k < res.s.size(); ++k) {
    EXPECT_GT(res.s(k), res.s(k - 1));
    EXPECT_LE(res.s(k) - res.s(k - 1), 1e-3 + 1e-12);
  }
  for (double t : transition_points(r, q)) EXPECT_LT((res.s.array() - t).abs().minCoeff(), 1e-12) << t;
  EXPECT_TRUE(res.positions.allFinite());
  EXPECT_TRUE(res.tip.allFinite());
  EXPECT_EQ(res.tip, Eigen::Vector3d(res.positions.col(res.positions.cols() - 1)));
  EXPECT_TRUE(std::isfinite(res.residual));
  EXPECT_LT(res.residual, 1e-5);
}

INSTANTIATE_TEST_SUITE_P(Models, ShapeBattery,
                         ::testing::Values(ShapeModelKind::Cosserat, ShapeModelKind::Pcs, ShapeModelKind::Pcc),
                         [](const auto& info) { return std::string(to_string(info.param)); });

TEST(ShapeModels, PcsAgreesWithCosseratAlongThePaperPath) {
  const Robot r = ctrforce::testing::paper_table2_robot();
  for (double u : {0.0, 0.5, 1.0}) {
    const Actuation q = ctrforce::testing::paper_path(u);
    for (const Loads& loads : {Loads{}, Loads::tip(Eigen::Vector3d(0, 0.03, 0), q.robot_length())}) {
      const ShapeResult c = compute_shape(ShapeModelKind::Cosserat, r, q, loads);
      const ShapeResult p = compute_shape(ShapeModelKind::Pcs, r, q, loads);
      const double L = q.robot_length();
      EXPECT_LT((c.tip - p.tip).norm() / L, 1e-3) << "u = " << u << ", " << loads.point_forces.size() << " force(s)";
      EXPECT_LT(ctrforce::testing::mean_shape_error(c.s, c.positions, p.s, p.positions, L) / L, 5e-4);
    }
  }
}

TEST(ShapeModels, ParseModelNames) {
  EXPECT_EQ(parse_shape_model("pcs"), ShapeModelKind::Pcs);
  EXPECT_EQ(parse_shape_model("cosserat"), ShapeModelKind::Cosserat);
  EXPECT_THROW(parse_shape_model("fem"), InputError);
}

}  // namespace
