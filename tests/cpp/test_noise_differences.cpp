// The tracker noise's evidence from second differences (estimator/noise_differences.hpp): on a
// sensor moved by the actuation and by a ramping force, |d|^2 / 18 is the noise variance; a jump
// or a dropout restarts the differences; a snap is clipped.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "ctrforce/estimator/noise_differences.hpp"

using namespace ctrforce;

namespace {

// Two sensors: sensor 0 moved by the actuation (a circle of 20 mm radius at 0.5 rad/s, the model
// predicting it from the last force), sensor 1 by a force ramping its position by 0.3 mm per
// sample that the model does not know of; noise 0.1 and 0.4 mm per coordinate.
struct Log {
  std::mt19937 rng{11};
  std::normal_distribution<double> n01;
  Eigen::Vector2d sigma{0.1e-3, 0.4e-3};

  Eigen::Matrix3Xd truth(int k) const {
    Eigen::Matrix3Xd p(3, 2);
    const double a = 0.5 * 0.01 * k;
    p.col(0) = Eigen::Vector3d(0.02 * std::cos(a), 0.02 * std::sin(a), 0.1);
    p.col(1) = Eigen::Vector3d(0.0, 0.3e-3 * k, 0.12);
    return p;
  }
  Eigen::Matrix3Xd measured(int k) {
    Eigen::Matrix3Xd y = truth(k);
    for (int s = 0; s < 2; ++s)
      for (int c = 0; c < 3; ++c) y(c, s) += sigma(s) * n01(rng);
    return y;
  }
  // The model at the last force: sensor 0 where the actuation puts it, sensor 1 held.
  Eigen::Matrix3Xd predicted(int k, int force_sample) const {
    Eigen::Matrix3Xd p = truth(k);
    p.col(1) = truth(force_sample).col(1);
    return p;
  }
};

}  // namespace

TEST(NoiseDifferences, TheSecondDifferencesAreTheNoiseBehindAMovingSensorAndARamp) {
  Log log;
  NoiseDifferences d;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::VectorXd squared;
  int count = 0;
  for (int k = 0; k < 4000; ++k) {
    const Eigen::Matrix3Xd y = log.measured(k);
    // prior: the last posterior's force at this actuation; posterior: this sample's force
    if (d.observe(y, log.predicted(k, k - 1), log.predicted(k, k), false, log.sigma, squared)) {
      sum += squared;
      ++count;
    }
  }
  EXPECT_EQ(count, 3998);  // from the third sample on
  const Eigen::Vector2d sigma = (sum / (count * NoiseDifferences::kCoordinates)).cwiseSqrt();
  EXPECT_NEAR(sigma(0), 0.1e-3, 0.005e-3);
  EXPECT_NEAR(sigma(1), 0.4e-3, 0.02e-3);
}

TEST(NoiseDifferences, AJumpOrADropoutRestartsThemAndASnapIsClipped) {
  Log log;
  NoiseDifferences d;
  Eigen::VectorXd squared;
  auto at = [&](int k, bool jump, const Eigen::Matrix3Xd& y) {
    return d.observe(y, log.predicted(k, k - 1), log.predicted(k, k), jump, log.sigma, squared);
  };
  EXPECT_FALSE(at(0, false, log.measured(0)));
  EXPECT_FALSE(at(1, false, log.measured(1)));
  EXPECT_TRUE(at(2, false, log.measured(2)));
  EXPECT_FALSE(at(3, true, log.measured(3)));  // the gate fired
  EXPECT_FALSE(at(4, false, log.measured(4)));
  EXPECT_TRUE(at(5, false, log.measured(5)));
  Eigen::Matrix3Xd dropout = log.measured(6);
  dropout(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(at(6, false, dropout));
  EXPECT_FALSE(at(7, false, log.measured(7)));
  EXPECT_FALSE(at(8, false, log.measured(8)));
  EXPECT_TRUE(at(9, false, log.measured(9)));
  Eigen::Matrix3Xd snap = log.measured(10);
  snap.col(0).x() += 0.01;  // 10 mm, 100 sigma
  ASSERT_TRUE(at(10, false, snap));
  EXPECT_DOUBLE_EQ(squared(0), NoiseDifferences::kClip * NoiseDifferences::kCoordinates * 1e-8);
  EXPECT_LT(squared(1), NoiseDifferences::kClip * NoiseDifferences::kCoordinates * 0.16e-6);
}
