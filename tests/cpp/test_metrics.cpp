// The scores of estimates against the truth (simulation/metrics.hpp), on hand-worked cases.
#include <gtest/gtest.h>

#include <cmath>

#include "ctrforce/simulation/metrics.hpp"

using namespace ctrforce;
using metrics::Rows;

namespace {
Rows rows(std::initializer_list<Eigen::RowVector3d> r) {
  Rows out(static_cast<Eigen::Index>(r.size()), 3);
  Eigen::Index i = 0;
  for (const auto& v : r) out.row(i++) = v;
  return out;
}
}  // namespace

TEST(Metrics, TipAndForceErrorsAsDefined) {
  const Rows tip = rows({{0.003, 0.004, 0.1}, {0, 0, 0.1}}), true_tip = rows({{0, 0, 0.1}, {0, 0, 0.1}});
  const Eigen::VectorXd je = metrics::tip_error(tip, true_tip, Eigen::Vector2d(0.1, 0.2));
  EXPECT_DOUBLE_EQ(je(0), 0.05);
  EXPECT_DOUBLE_EQ(je(1), 0.0);
  // Errors 0 and 1 N against a 1 N force: mean 0.5 of an RMS force of 1 N.
  const Rows f = rows({{1, 0, 0}, {0, 0, 0}}), t = rows({{1, 0, 0}, {1, 0, 0}});
  EXPECT_DOUBLE_EQ(metrics::force_error_of_rms_force(f, t), 0.5);
  metrics::Mask first(2);
  first << true, false;
  EXPECT_DOUBLE_EQ(metrics::force_error_of_rms_force(f, t, first), 0.0);
  // Per sample relative: 2 N for 1 N is 100 %; a sample without a true force is left out.
  EXPECT_DOUBLE_EQ(metrics::mean_relative_force_error(rows({{2, 0, 0}, {5, 0, 0}}), rows({{1, 0, 0}, {0, 0, 0}})), 1.0);
  EXPECT_TRUE(std::isnan(metrics::force_error_of_rms_force(f, Rows::Zero(2, 3))));
  // The mean force (1, 0, 0) for a true 2 N along x: half the magnitude, no angle.
  const metrics::MeanForceError m =
      metrics::mean_force_error(rows({{1, 1, 0}, {1, -1, 0}}), rows({{2, 0, 0}, {2, 0, 0}}));
  EXPECT_DOUBLE_EQ(m.magnitude, 0.5);
  EXPECT_NEAR(m.angle_deg, 0.0, 1e-12);
  EXPECT_NEAR(metrics::mean_force_error(rows({{0, 1, 0}}), rows({{1, 0, 0}})).angle_deg, 90.0, 1e-12);
}

TEST(Metrics, LateralErrorCoverageSettleAndRelease) {
  // An error (3, 0, 4) with the backbone along z: 3 N lateral, of a 5 N axial force.
  const metrics::LateralForceError l =
      metrics::lateral_force_error(rows({{3, 0, 9}}), rows({{0, 0, 5}}), rows({{0, 0, 1}}));
  EXPECT_DOUBLE_EQ(l.of_force, 0.6);
  EXPECT_TRUE(std::isnan(l.of_lateral));  // no lateral true force to compare with
  const Eigen::Vector3d c =
      metrics::coverage(rows({{0.5, 2, 0}, {0, 0, 3}}), Rows::Zero(2, 3), rows({{1, 1, 1}, {1, 1, 1}}));
  EXPECT_TRUE(c.isApprox(Eigen::Vector3d(1.0, 0.5, 0.5)));
  // A 1 N contact from sample 2; the estimate is within 30 % from sample 6 on, for good.
  const long n = 30;
  Rows truth = Rows::Zero(n, 3), est = Rows::Zero(n, 3);
  for (long k = 2; k < 20; ++k) truth(k, 0) = 1.0;
  for (long k = 6; k < 24; ++k) est(k, 0) = k < 20 ? 0.9 : 0.2;
  EXPECT_EQ(metrics::settle_samples(est, truth, 2), 4);
  // Released at 20: over samples 22-25 the estimate keeps 0.2 N in two of four, of a 1 N force.
  EXPECT_DOUBLE_EQ(metrics::left_after_release(est, truth, 20, 2, 4), 0.2 * 2 / 4);
  EXPECT_THROW(metrics::settle_samples(est, truth, n), InputError);
  EXPECT_THROW(metrics::coverage(est, truth.topRows(3), est), InputError);
}
