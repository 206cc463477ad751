// Robot TOML parsing and errors (DESIGN §2), number lists, the shipped robot files.
#include <gtest/gtest.h>

#include "ctrforce/io.hpp"

using namespace ctrforce;

namespace {
const char* kTube = R"(
[[tube]]
outer_diameter = 0.515e-3
inner_diameter = 0.385e-3
straight_length = 0.165
curved_length = 0.100
youngs_modulus = 70e9
shear_modulus = 26.31e9
precurvature = 6.46
)";

std::string parse_error(const std::string& text) {
  try {
    parse_robot_toml(text, "r.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(RobotToml, ParsesTubesAndSensors) {
  const Robot r = parse_robot_toml(std::string("name = \"x\"\n") + kTube + "[[sensor]]\nfraction = 0.5\n", "r.toml");
  ASSERT_EQ(r.tube_count(), 1);
  EXPECT_EQ(r.name, "x");
  EXPECT_DOUBLE_EQ(r.tubes[0].shear_modulus, 26.31e9);
  ASSERT_EQ(r.sensor_fractions.size(), 1u);
  EXPECT_DOUBLE_EQ(r.sensor_fractions[0], 0.5);
}

TEST(RobotToml, ErrorsNameFileTubeAndKey) {
  std::string t = kTube;
  EXPECT_EQ(parse_error(t + "[[tube]]\nouter_diameter = 1e-3\n"), "r.toml: tube 2: missing key 'inner_diameter'");
  EXPECT_EQ(parse_error(t + "colour = 1\n"), "r.toml: tube 1: unknown key 'colour'");
  EXPECT_EQ(parse_error("robot_mass = 1\n" + t), "r.toml: unknown key 'robot_mass' (expected name, [[tube]], [[sensor]])");
  std::string nan_tube = t;
  nan_tube.replace(nan_tube.find("6.46"), 4, "nan");
  EXPECT_EQ(parse_error(nan_tube), "r.toml: tube 1: key 'precurvature' is not finite");
  std::string str_tube = t;
  str_tube.replace(str_tube.find("6.46"), 4, "\"big\"");
  EXPECT_EQ(parse_error(str_tube), "r.toml: tube 1: key 'precurvature' must be a number");
  EXPECT_EQ(parse_error("name = \"x\"\n"), "r.toml: no [[tube]] entries (need at least one tube)");
  EXPECT_NE(parse_error("[[tube]\n").find("r.toml:1: TOML syntax error"), std::string::npos);
  EXPECT_EQ(parse_error(t + "[[sensor]]\nfraction = 2\n"), "r.toml: sensor 1: fraction = 2 must be in (0, 1]");
  EXPECT_EQ(parse_error(t + "[[sensor]]\nat = 2\n"), "r.toml: sensor 1: unknown key 'at'");
}

TEST(RobotToml, IntegersAreNumbers) {
  std::string t = kTube;
  t.replace(t.find("6.46"), 4, "0");
  EXPECT_EQ(parse_robot_toml(t, "r.toml").tubes[0].precurvature, 0.0);
}

TEST(RobotToml, ShippedRobotsLoad) {
  const Robot t2 = load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table2.toml");
  EXPECT_EQ(t2.tube_count(), 3);
  EXPECT_DOUBLE_EQ(t2.tubes[2].precurvature, 5.0);
  const Robot t1 = load_robot(std::string(CTRFORCE_SOURCE_DIR) + "/robots/paper_table1.toml");
  EXPECT_EQ(t1.tube_count(), 2);
  EXPECT_DOUBLE_EQ(t1.tubes[0].curved_length, 0.125);
  try {
    load_robot("/nonexistent/robot.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/robot.toml: cannot open file");
  }
}

TEST(NumberList, ParsesAndReports) {
  EXPECT_EQ(parse_number_list("1, 2.5,-3e-1", "--x"), (std::vector<double>{1, 2.5, -0.3}));
  try {
    parse_number_list("1,abc", "--alpha");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--alpha: 'abc' is not a number (in '1,abc')");
  }
  try {
    parse_number_list("1,2", "--tip-force", 3);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "--tip-force: expected 3 values, got 2 (in '1,2')");
  }
  EXPECT_THROW(parse_number_list("1,,2", "--x"), InputError);
  EXPECT_THROW(parse_number_list("nan", "--x"), InputError);
}
