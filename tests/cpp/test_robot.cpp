// Robot, actuation and load validation; segmentation (issue 2, item 2).
#include <gtest/gtest.h>

#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;

namespace {
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(Robot, StiffnessFromGeometry) {
  const Robot r = ctrforce::test::table2_robot();
  const double I = kPi / 64 * (std::pow(0.515e-3, 4) - std::pow(0.385e-3, 4));
  EXPECT_DOUBLE_EQ(r.tubes[0].second_moment(), I);
  EXPECT_DOUBLE_EQ(r.tubes[0].polar_moment(), 2 * I);
  EXPECT_DOUBLE_EQ(r.tubes[0].bending_stiffness(), 70e9 * I);
  EXPECT_DOUBLE_EQ(r.tubes[0].length(), 0.265);
}

TEST(Robot, ValidationNamesTubeAndKey) {
  Robot r = ctrforce::test::table2_robot();
  r.tubes[1].inner_diameter = 0.8e-3;
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }),
            "r.toml: tube 2: inner_diameter = 0.0008 must be < outer_diameter = 0.00076");
  r = ctrforce::test::table2_robot();
  r.tubes[2].inner_diameter = 0.7e-3;
  EXPECT_NE(error_of([&] {
              r.validate("r.toml");
            }).find("tube 3: inner_diameter = 0.0007 is smaller than the outer_diameter = 0.00076 of tube 2"),
            std::string::npos);
  r = ctrforce::test::table2_robot();
  r.tubes[0].youngs_modulus = 0;
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }), "r.toml: tube 1: youngs_modulus = 0 must be > 0");
  r = ctrforce::test::table2_robot();
  r.tubes[0].shear_modulus = std::nan("");
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }), "r.toml: tube 1: shear_modulus is not finite");
  r = ctrforce::test::table2_robot();
  r.tubes[0].curved_length = -0.1;
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }), "r.toml: tube 1: curved_length = -0.1 must be >= 0");
  r = ctrforce::test::table2_robot();
  r.tubes[0].curved_length = 0;
  r.tubes[0].straight_length = 0;
  EXPECT_NE(error_of([&] { r.validate("r.toml"); }).find("zero total length"), std::string::npos);
  r = ctrforce::test::table2_robot();
  r.tubes[0].outer_diameter = -1;
  EXPECT_NE(error_of([&] { r.validate("r.toml"); }).find("tube 1: outer_diameter = -1 must be > 0"), std::string::npos);
  r = ctrforce::test::table2_robot();
  r.sensor_fractions = {0.5, 1.5};
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }), "r.toml: sensor 2: fraction = 1.5 must be in (0, 1]");
  r = ctrforce::test::table2_robot();
  r.tubes[0].precurvature = 0;
  r.tubes[1].curved_length = 0;
  EXPECT_EQ(error_of([&] { r.validate("r.toml"); }), "<no error>");  // straight tubes are valid
}

TEST(Actuation, ValidationNamesTheValue) {
  const Robot r = ctrforce::test::table2_robot();
  EXPECT_EQ(error_of([&] {
              make_q({0, 0}, {0.2, 0.1, 0.05}).validate(r);
            }),
            "actuation: expected 3 alpha values, got 2");
  EXPECT_EQ(error_of([&] { make_q({0, 0, 0}, {0.2, 0.1}).validate(r); }), "actuation: expected 3 beta values, got 2");
  EXPECT_EQ(error_of([&] {
              make_q({0, std::nan(""), 0}, {0.2, 0.1, 0.05}).validate(r);
            }),
            "actuation: alpha_2 is not finite");
  EXPECT_EQ(error_of([&] {
              make_q({0, 0, 0}, {0.2, 0.1, 0.12}).validate(r);
            }),
            "actuation: beta_3 = 0.12 exceeds beta_2 = 0.1 (need beta_1 >= beta_2 >= ... > 0)");
  EXPECT_EQ(error_of([&] {
              make_q({0, 0, 0}, {0.3, 0.1, 0.05}).validate(r);
            }),
            "actuation: beta_1 = 0.3 exceeds the length of tube 1 (0.265 m)");
  EXPECT_EQ(error_of([&] { make_q({0, 0, 0}, {0.2, 0.1, 0}).validate(r); }), "actuation: beta_3 = 0 must be > 0");
  EXPECT_EQ(error_of([&] { make_q({0, 0, 0}, {0.2, 0.1, 0.05}).validate(r); }), "<no error>");
}

TEST(Loads, ValidationAndInternalForce) {
  Loads l = Loads::tip(Eigen::Vector3d(1, 0, 0), 0.2);
  l.point_forces.push_back({0.1, Eigen::Vector3d(0, 1, 0)});
  l.distributed_forces.push_back({0.05, 0.15, Eigen::Vector3d(0, 0, 2)});
  EXPECT_TRUE(l.internal_force(0.0).isApprox(Eigen::Vector3d(1, 1, 0.2)));
  EXPECT_TRUE(l.internal_force(0.12).isApprox(Eigen::Vector3d(1, 0, 0.06)));
  EXPECT_TRUE(l.internal_force(0.2).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_EQ(error_of([&] { l.validate(0.2); }), "<no error>");
  Loads bad = Loads::tip(Eigen::Vector3d(1, 0, 0), 0.3);
  EXPECT_EQ(error_of([&] { bad.validate(0.2); }), "loads: point force 1 at s = 0.3 is outside the robot [0, 0.2] m");
  Loads nan;
  nan.distributed_forces.push_back({0.0, 0.1, Eigen::Vector3d(std::nan(""), 0, 0)});
  EXPECT_EQ(error_of([&] { nan.validate(0.2); }), "loads: distributed force 1 has a non-finite value");
}

TEST(Segmentation, SectionsHaveConstantTubeSetsAndCurvatures) {
  const Robot r = ctrforce::test::table2_robot();
  const Actuation q = make_q({0, 0, 0}, {0.2, 0.12, 0.06});
  // Curved starts: tube 1 at 0.1, tube 2 at 0.07, tube 3 at 0.01.
  const std::vector<double> expect = {0.0, 0.01, 0.06, 0.07, 0.1, 0.12, 0.2};
  const auto t = transition_points(r, q);
  ASSERT_EQ(t.size(), expect.size());
  for (std::size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i], expect[i], 1e-15);
  const auto sec = segment(r, q, {0.15});
  ASSERT_EQ(sec.size(), 7u);
  EXPECT_EQ(sec[0].tube_count, 3);
  EXPECT_DOUBLE_EQ(sec[0].precurvature(2), 0.0);
  EXPECT_DOUBLE_EQ(sec[1].precurvature(2), 5.0);
  EXPECT_EQ(sec[2].tube_count, 2);
  EXPECT_DOUBLE_EQ(sec[3].precurvature(1), 6.2);
  EXPECT_DOUBLE_EQ(sec[3].precurvature(0), 0.0);
  EXPECT_DOUBLE_EQ(sec[4].precurvature(0), 6.46);
  EXPECT_EQ(sec[5].tube_count, 1);
  EXPECT_NEAR(sec[5].s_end, 0.15, 1e-15);
}

TEST(Actuation, FromQRejectsOddOrWrongLengths) {
  EXPECT_THROW(Actuation::from_q(Eigen::VectorXd::Zero(5)), InputError);
  EXPECT_THROW(Actuation::from_q(Eigen::VectorXd::Zero(4), 3), InputError);
  EXPECT_EQ(Actuation::from_q(Eigen::VectorXd::Zero(6), 3).alpha.size(), 3);
}
