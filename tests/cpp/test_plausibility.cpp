// Implausible tracker measurements (estimator/plausibility.hpp): a sensor far from the robot or a
// jump between samples is reported per sensor; dropouts and ordinary motion are not.
#include <limits>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"

using namespace ctrforce;

TEST(Plausibility, FarSensorsAndJumpsAreReportedPerSensor) {
  PlausibilityCheck check;  // 5 robot lengths away, 0.5 robot lengths per sample
  const double L = 0.2;
  Eigen::Matrix3Xd model(3, 2), y(3, 2);
  model << 0.01, 0.09, 0.0, 0.01, 0.1, 0.16;
  y = model;
  EXPECT_TRUE(check.check(y, model, L).empty());
  y(1, 1) += 0.05;  // ordinary motion and model error
  EXPECT_TRUE(check.check(y, model, L).empty());
  y(0, 1) = 10.0;  // sensor 2 jumps 10 m away
  const auto w = check.check(y, model, L);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].rfind("sensor 2 is 9.91 m from the estimated robot (more than 5 robot lengths)", 0), 0u) << w[0];
  EXPECT_EQ(w[1].rfind("sensor 2 moved 9.91 m since the previous sample", 0), 0u) << w[1];
  y.col(0).setConstant(std::numeric_limits<double>::quiet_NaN());  // a dropout: nothing to say
  y(0, 1) = 0.09;                                                  // back: a jump again, but no longer far
  const auto back = check.check(y, model, L);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_NE(back[0].find("moved"), std::string::npos);
  PlausibilityCheck off({0.0, 0.0});
  y(0, 1) = 10.0;
  EXPECT_TRUE(off.check(y, model, L).empty());
}
