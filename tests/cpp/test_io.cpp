// Robot TOML parsing and errors (docs/reference/file-formats.md), number lists, the shipped robot files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "ctrforce/io.hpp"
#include "ctrforce/simulation/load_kinds.hpp"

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
  EXPECT_EQ(parse_error("robot_mass = 1\n" + t),
            "r.toml: unknown key 'robot_mass' (expected name, [[tube]], [[sensor]])");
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

TEST(RobotToml, ImplausibleValuesNameTheKeyAndTheRange) {
  auto with = [](const std::string& from, const std::string& to) {
    std::string t = kTube;
    t.replace(t.find(from), from.size(), to);
    return parse_error(t);
  };
  EXPECT_EQ(with("youngs_modulus = 70e9", "youngs_modulus = 1e308"),
            "r.toml: tube 1: youngs_modulus = 1e+308 is implausible: expected 100000 to 1e+13 Pa");
  EXPECT_NE(with("shear_modulus = 26.31e9", "shear_modulus = 5e-324").find("tube 1: shear_modulus"), std::string::npos);
  EXPECT_NE(with("precurvature = 6.46", "precurvature = 1e308").find("bending strain"), std::string::npos);
  EXPECT_NE(with("outer_diameter = 0.515e-3", "outer_diameter = 0.515").find("outer_diameter = 0.515 is implausible"),
            std::string::npos);
  EXPECT_NE(with("curved_length = 0.100", "curved_length = 100").find("curved_length = 100 is implausible"),
            std::string::npos);
  EXPECT_EQ(with("precurvature = 6.46", "precurvature = -6.46"), "<no error>");  // sign is a direction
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

namespace {
Robot two_tubes() {
  Robot r;
  r.tubes = {Tube{0.515e-3, 0.385e-3, 0.165, 0.125, 70e9, 26.3e9, 6.46},
             Tube{0.76e-3, 0.55e-3, 0.105, 0.065, 70e9, 26.3e9, 6.2}};
  return r;
}
std::string log_error(const std::string& text, int sensors = 1) {
  std::istringstream in(text);
  const Robot r = two_tubes();
  try {
    TrackerLogReader reader(in, "log.csv", r, sensors);
    TrackerSample s;
    while (reader.next(s)) {
    }
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
const char* kHeader = "t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,extra\n";
}  // namespace

TEST(TrackerLog, ReadsColumnsByNameInAnyOrder) {
  std::istringstream in("z_1,t,beta_2,alpha_1,x_1,beta_1,y_1,alpha_2\n0.2,0.5,0.1,0.3,0.01,0.19,0.02,0.4\r\n\n");
  const Robot r = two_tubes();
  TrackerLogReader reader(in, "log.csv", r, 1);
  TrackerSample s;
  ASSERT_TRUE(reader.next(s));
  EXPECT_DOUBLE_EQ(s.t, 0.5);
  EXPECT_DOUBLE_EQ(s.q.alpha(1), 0.4);
  EXPECT_DOUBLE_EQ(s.q.beta(0), 0.19);
  EXPECT_TRUE(s.positions.col(0).isApprox(Eigen::Vector3d(0.01, 0.02, 0.2)));
  EXPECT_EQ(s.line, 2);
  EXPECT_FALSE(reader.next(s));
}

TEST(TrackerLog, MalformedRowsNameFileAndLine) {
  const std::string h = kHeader;
  const std::string ok = "0,0,0,0.19,0.1,0,0,0.18,junk\n";
  EXPECT_EQ(log_error(h + ok + ok), "<no error>");
  EXPECT_EQ(log_error(h + ok + "0.1,0,0,0.19,0.1,0,inf,0.18,x\n"), "log.csv:3: column 'y_1' is not finite");
  EXPECT_EQ(log_error(h + ok + "0.1,0,0,0.19,0.1,0,abc,0.18,x\n"), "log.csv:3: column 'y_1': 'abc' is not a number");
  EXPECT_EQ(log_error(h + ok + "0.1,0,,0.19,0.1,0,0.1,0.18,x\n"),
            "log.csv:3: column 'alpha_2': '' is not a number");  // an empty position is a dropout
  EXPECT_EQ(log_error(h + ok + "0.1,0,0,0.19,0.1,0,0.18\n"), "log.csv:3: expected 9 fields, got 7");
  EXPECT_EQ(log_error(h + "1,0,0,0.19,0.1,0,0,0.18,x\n" + ok), "log.csv:3: time 0 goes backwards (previous row 1)");
  EXPECT_EQ(log_error(h + "0,0,0,0.1,0.12,0,0,0.18,x\n"),
            "log.csv:2: beta_2 = 0.12 exceeds beta_1 = 0.1 (need beta_1 >= beta_2 >= ... > 0)");
  EXPECT_NE(log_error(h + ok, 2).find("log.csv:1: missing column 'x_2'"), std::string::npos);
  // a second sensor in the log, one location given: its columns would be read as the wrong sensor's
  EXPECT_EQ(log_error("t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,x_2,y_2,z_2\n0,0,0,0.19,0.1,0,0,0.1,0,0,0.18\n"),
            "log.csv:1: column 'x_2' but 1 sensor location(s) given (--sensors, or the robot file's [[sensor]] "
            "entries): give one per sensor of the log");
  EXPECT_EQ(log_error(""), "log.csv: empty log (a header row is required)");
  EXPECT_EQ(log_error("t,t\n"), "log.csv:1: duplicate column 't'");
}

TEST(TrackerLog, OrientationsAreOptionalPerSensorAndAllFourOrNone) {
  const Robot r = two_tubes();
  std::istringstream in(
      "t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,qz_1,qw_1,qx_1,qy_1,x_2,y_2,z_2\n"
      "0,0,0,0.19,0.1,0,0,0.18,0.1,0.9,0.2,0.3,0,0,0.1\n"
      "0.01,0,0,0.19,0.1,0,0,0.18,,,,,0,0,0.1\n");
  TrackerLogReader reader(in, "log.csv", r, 2);
  EXPECT_TRUE(reader.has_orientations());
  TrackerSample s;
  ASSERT_TRUE(reader.next(s));
  ASSERT_EQ(s.orientations.cols(), 2);
  EXPECT_TRUE(s.orientations.col(0).isApprox(Eigen::Vector4d(0.9, 0.2, 0.3, 0.1)));  // qw, qx, qy, qz
  EXPECT_TRUE(s.orientations.col(1).hasNaN());                                       // sensor 2 has none
  ASSERT_TRUE(reader.next(s));
  EXPECT_TRUE(s.orientations.col(0).hasNaN());  // an empty orientation is a dropout of it
  EXPECT_TRUE(s.positions.allFinite());
  // Without quaternion columns: no orientations.
  std::istringstream plain(std::string(kHeader) + "0,0,0,0.19,0.1,0,0,0.18,x\n");
  TrackerLogReader plain_reader(plain, "log.csv", r, 1);
  EXPECT_FALSE(plain_reader.has_orientations());
  ASSERT_TRUE(plain_reader.next(s));
  EXPECT_EQ(s.orientations.cols(), 0);
  EXPECT_EQ(log_error("t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,qw_1,qx_1\n"),
            "log.csv:1: missing column 'qy_1' (sensor 1 has some of qw_1, qx_1, qy_1, qz_1: give all four)");
  EXPECT_EQ(log_error("t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,qw_1,qx_1,qy_1,qz_1\n"
                      "0,0,0,0.19,0.1,0,0,0.18,1,0,abc,0\n"),
            "log.csv:2: column 'qy_1': 'abc' is not a number");
}

namespace {
std::string tracker_error(const std::string& text) {
  try {
    parse_tracker_toml(text, "t.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(TrackerToml, EmptyIsTheIdentityAndEveryFormRoundTrips) {
  EXPECT_TRUE(parse_tracker_toml("", "t.toml").is_identity());
  const TrackerFrame f = parse_tracker_toml(
      "units = \"mm\"\n[registration]\nquaternion = [0.9659258262890683, 0, 0, 0.25881904510252074]\n"
      "translation = [20, -5, 1]\n[[sensor]]\noffset_m = [0, 0.001, 0.003]\n"
      "[actuation]\nalpha_offset_rad = [0.01, -0.02]\nbeta_offset_m = [0.001, 0]\n",
      "t.toml");
  EXPECT_EQ(f.units, "mm");
  EXPECT_DOUBLE_EQ(f.metres_per_unit, 1e-3);
  EXPECT_TRUE(f.rotation.isApprox(Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix(), 1e-12));
  ASSERT_EQ(f.sensor_offsets_m.cols(), 1);
  EXPECT_DOUBLE_EQ(f.sensor_offsets_m(2, 0), 0.003);
  const TrackerFrame g = parse_tracker_toml(format_tracker_toml(f, "fitted by a test\nsecond line"), "t2.toml");
  EXPECT_EQ(g.units, "mm");
  EXPECT_LT((g.rotation - f.rotation).norm(), 1e-15);
  EXPECT_EQ(g.translation, f.translation);
  EXPECT_EQ(g.sensor_offsets_m, f.sensor_offsets_m);
  EXPECT_EQ(g.alpha_offset_rad, f.alpha_offset_rad);
  EXPECT_EQ(g.beta_offset_m, f.beta_offset_m);
  // The 4x4 form (translation in the log's units, as tracker software exports it).
  const TrackerFrame h = parse_tracker_toml(
      "[registration]\nmatrix = [[0, -1, 0, 10], [1, 0, 0, 0], [0, 0, 1, -2], [0, 0, 0, 1]]\n", "t.toml");
  const Eigen::Matrix3Xd p = h.positions_to_base(Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(p.col(0).isApprox(Eigen::Vector3d(8, 1, 1)));
  EXPECT_TRUE(h.positions_to_log(p).col(0).isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST(TrackerToml, ErrorsNameFileSectionAndKey) {
  EXPECT_EQ(tracker_error("unit = \"mm\"\n"),
            "t.toml: unknown key 'unit' (expected units, [registration], [[sensor]], [actuation])");
  EXPECT_EQ(tracker_error("units = \"cm\"\n"), "t.toml: units = 'cm': expected \"m\" or \"mm\"");
  EXPECT_EQ(tracker_error("[registration]\nquaternion = [1, 0, 0]\n"),
            "t.toml: [registration]: key 'quaternion' needs 4 values, got 3");
  EXPECT_EQ(tracker_error("[registration]\nquaternion = [2, 0, 0, 0]\n"),
            "t.toml: [registration]: key 'quaternion' (qw, qx, qy, qz) has norm 2, expected 1");
  EXPECT_NE(tracker_error("[registration]\nmatrix = [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n")
                .find("t.toml: [registration]: key 'matrix': the upper left 3 x 3 is not a rotation"),
            std::string::npos);
  EXPECT_EQ(tracker_error("[registration]\nmatrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]\n"),
            "t.toml: [registration]: key 'matrix': the last row must be 0, 0, 0, 1");
  EXPECT_EQ(tracker_error("[[sensor]]\noffset = [0, 0, 1]\n"), "t.toml: sensor 1: unknown key 'offset'");
  EXPECT_EQ(tracker_error("[actuation]\nalpha_offset = [0]\n"),
            "t.toml: [actuation]: unknown key 'alpha_offset' (expected alpha_offset_rad, beta_offset_m)");
}

TEST(TrackerLog, AFrontEndTurnsTrackerRowsIntoTheModelsConventions) {
  const Robot r = two_tubes();
  TrackerFrame f;
  f.rotation = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  f.translation = Eigen::Vector3d(0, 0, 10);
  f.units = "mm";
  f.metres_per_unit = 1e-3;
  f.alpha_offset_rad = Eigen::Vector2d(0.1, 0.0);
  f.beta_offset_m = Eigen::Vector2d(0.0, 0.002);
  std::istringstream in(
      "t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,qw_1,qx_1,qy_1,qz_1\n"
      "0,0.2,0,0.19,0.1,1,170,3,1,0,0,0\n");
  TrackerLogReader reader(in, "log.csv", r, 1, &f);
  TrackerSample s;
  ASSERT_TRUE(reader.next(s));
  EXPECT_DOUBLE_EQ(s.q.alpha(0), 0.3);
  EXPECT_DOUBLE_EQ(s.q.beta(1), 0.102);
  EXPECT_TRUE(s.positions.col(0).isApprox(Eigen::Vector3d(0.001, -0.003, 0.180), 1e-12));
  const Eigen::Quaterniond qr(f.rotation);
  EXPECT_TRUE(s.orientations.col(0).isApprox(Eigen::Vector4d(qr.w(), qr.x(), qr.y(), qr.z()), 1e-12));
  TrackerFrame two_offsets;
  two_offsets.sensor_offsets_m.setZero(3, 2);
  std::istringstream again("t\n");
  try {
    TrackerLogReader bad(again, "log.csv", r, 1, &two_offsets);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "log.csv: 2 [[sensor]] offsets for 1 sensor(s)");
  }
}

TEST(RobotToml, FormatRoundTripsExactly) {
  Robot r = two_tubes();
  r.name = "calibrated \"x\"";
  r.tubes[0].precurvature = 1.0 / 3.0;
  r.sensor_fractions = {0.5, 1.0};
  const Robot back = parse_robot_toml(format_robot_toml(r, "fitted\nby a test"), "r.toml");
  EXPECT_EQ(back.name, r.name);
  ASSERT_EQ(back.tube_count(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(back.tubes[i].precurvature, r.tubes[i].precurvature);
    EXPECT_EQ(back.tubes[i].youngs_modulus, r.tubes[i].youngs_modulus);
    EXPECT_EQ(back.tubes[i].inner_diameter, r.tubes[i].inner_diameter);
  }
  EXPECT_EQ(back.sensor_fractions, r.sensor_fractions);
}

TEST(ObserverToml, ParsesKnownKeysAndRejectsOthers) {
  ObserverOptions o;
  PcsOptions p;
  parse_observer_toml(
      "gamma = 5\ntheta = 30.0\ndwell_samples = 20\nswitching = \"state\"\npieces_per_section = 8\nmidpoint = false\n",
      "obs.toml", o, p);
  EXPECT_DOUBLE_EQ(o.gamma, 5.0);
  EXPECT_DOUBLE_EQ(o.theta, 30.0);
  EXPECT_EQ(o.dwell_samples, 20);
  EXPECT_EQ(o.switching, Switching::State);
  EXPECT_EQ(p.pieces_per_section, 8);
  EXPECT_FALSE(p.midpoint);
  auto err = [](const std::string& text) {
    ObserverOptions oo;
    PcsOptions pp;
    try {
      parse_observer_toml(text, "obs.toml", oo, pp);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(err("gama = 1\n"), "obs.toml:1: unknown key 'gama' (see ctrforce estimate --print-config)");
  EXPECT_EQ(err("theta = -2\n"), "obs.toml: theta = -2 must be a number in (0, 1e+06]");
  EXPECT_EQ(err("dwell_samples = 2.5\n"), "obs.toml:1: key 'dwell_samples' must be an integer");
  EXPECT_EQ(err("switching = \"sometimes\"\n"), "obs.toml:1: key 'switching' must be one of \"dwell\", \"state\"");
}

TEST(Locations, TipCountOrFractions) {
  EXPECT_EQ(parse_locations("tip", "--forces"), (std::vector<double>{1.0}));
  EXPECT_EQ(parse_locations("4", "--forces"), (std::vector<double>{0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(parse_locations("0.5,1", "--sensors"), (std::vector<double>{0.5, 1.0}));
  EXPECT_THROW(parse_locations("0", "--forces"), InputError);
  EXPECT_THROW(parse_locations("0.5,1.5", "--sensors"), InputError);
}

TEST(TrackerLog, WholeLogsCountTheirColumnsKeepTheRestAndRoundTripExactly) {
  std::istringstream in(
      "t,alpha_1,alpha_2,beta_1,beta_2,x_1,y_1,z_1,x_2,y_2,z_2,qw_1,qx_1,qy_1,qz_1,load_fx,load_fy,load_fz,"
      "true_tip_x,note\n"
      "0,0.1,0.2,0.19,0.1,0.001,0.002,0.18,,,,1,0,0,0,0,-0.05,0,0.01,ok\n"
      "0.1,0.30000000000000004,0.2,0.19,0.1,1e-3,2e-3,0.18,0,0,0.1,,,,,0,-0.05,0,0.02,3\n");
  const TrackerLog log = read_tracker_log(in, "log.csv", {0, 0, true});
  EXPECT_EQ(log.rows(), 2);
  EXPECT_EQ(log.tubes(), 2);
  EXPECT_EQ(log.sensors(), 2);
  EXPECT_EQ(log.lines, (std::vector<long>{2, 3}));
  EXPECT_EQ(log.q(1, 0), 0.30000000000000004);
  EXPECT_TRUE(std::isnan(log.positions(0, 3)));  // sensor 2 dropped out on the first row
  EXPECT_EQ(log.positions(1, 5), 0.1);
  ASSERT_EQ(log.orientations.cols(), 8);
  EXPECT_EQ(log.orientations(0, 0), 1.0);
  EXPECT_TRUE(std::isnan(log.orientations(0, 4)) && std::isnan(log.orientations(1, 0)));
  ASSERT_EQ(log.loads.cols(), 3);
  EXPECT_EQ(log.loads(1, 1), -0.05);
  EXPECT_EQ(log.extra_names, (std::vector<std::string>{"true_tip_x", "note"}));
  EXPECT_EQ(log.extra(1, 0), 0.02);
  EXPECT_TRUE(std::isnan(log.extra(0, 1)));  // not a number: NaN, never an error
  EXPECT_EQ(log.extra(1, 1), 3.0);
  // Written and read back: the same doubles, NaN as "nan".
  std::ostringstream out;
  write_tracker_log(out, log);
  EXPECT_NE(out.str().find(",0.30000000000000004,"), std::string::npos);
  EXPECT_NE(out.str().find(",nan,"), std::string::npos);
  std::istringstream again(out.str());
  const TrackerLog back = read_tracker_log(again, "again.csv", {0, 0, true});
  EXPECT_TRUE(back.q == log.q && back.t == log.t && back.loads == log.loads);
  for (Eigen::Index i = 0; i < log.positions.size(); ++i)
    EXPECT_TRUE(back.positions(i) == log.positions(i) ||
                (std::isnan(back.positions(i)) && std::isnan(log.positions(i))));
  EXPECT_EQ(back.extra_names, log.extra_names);
}

TEST(TrackerLog, WholeLogErrorsNameTheFileLineOrArray) {
  const auto error = [](const std::string& text, TrackerLogLayout layout = {}) {
    std::istringstream in(text);
    try {
      read_tracker_log(in, "log.csv", layout);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(error("t,alpha_1,beta_1,x_1,y_1\n"),
            "log.csv:1: need columns t, alpha_k and beta_k per tube, x_k, y_k and z_k per sensor");
  EXPECT_EQ(error("t,alpha_1,beta_1,x_1,y_1,z_1,load_fx\n"),
            "log.csv:1: known loads need all of load_fx, load_fy, load_fz");
  EXPECT_EQ(error("t,alpha_1,beta_1,x_1,y_1,z_1,load_fx,load_fy,load_fz\n0,0,0.1,0,0,0.1,0,,0\n"),
            "log.csv:2: column 'load_fy': '' is not a number");
  EXPECT_EQ(error("t,alpha_1,beta_1,x_1,y_1,z_1\n0,0,0.1,0,0,0.1\n", {2, 1, false}).substr(0, 33),
            "log.csv:1: missing column 'alpha_");
  EXPECT_EQ(error("t,alpha_1,beta_1,x_1,y_1,z_1\n"), "<no error>");  // no rows: the caller decides
  TrackerLog made;
  made.source = "made";
  made.t = Eigen::Vector2d(0, 1);
  made.q = Eigen::MatrixXd::Zero(2, 2);
  made.positions = Eigen::MatrixXd::Zero(2, 3);
  made.extra_names = {"x_1"};
  made.extra = Eigen::MatrixXd::Zero(2, 1);
  const auto invalid = [](const TrackerLog& l) {
    try {
      l.validate();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(invalid(made), "made: extra column 'x_1': the name of a column the log has or may have");
  made.extra_names = {"true_x_1"};
  EXPECT_EQ(invalid(made), "<no error>");
  made.t(1) = -1;
  EXPECT_EQ(invalid(made), "made: row 2: time -1 goes backwards");
  made.t(1) = 1;
  made.positions = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_EQ(invalid(made), "made: positions has 3 rows and 3 columns for 2 samples");
}

// The scenario file written back (format_scenario_toml, Scenario's pickle): every shipped
// scenario and one with every load kind at values other than their defaults read back to the
// same path and the same loads, sample by sample.
TEST(ScenarioToml, FormatRoundTripsEveryKeyAndLoadKind) {
  namespace fs = std::filesystem;
  std::vector<std::string> texts;
  for (const auto& entry : fs::directory_iterator(std::string(CTRFORCE_SOURCE_DIR) + "/scenarios"))
    if (entry.path().extension() == ".toml") texts.push_back(read_text_file(entry.path().string()));
  ASSERT_GT(texts.size(), 10u);
  texts.push_back(R"(name = "every kind"
samples = 7
dt = 0.02
sensors = [0.25, 0.5, 1]
noise_rms_3d = 3e-4
noise_seed = 9
orientations = true
orientation_noise_rms_3d = 0.01
[path]
waypoints = [[0.1, 0.2, 0.3, 0.2, 0.12, 0.06], [0.4, -0.2, 0.1, 0.21, 0.13, 0.07]]
[[load]]
type = "tip"
force = [0.01, -0.02, 0.003]
[[load]]
type = "ramp"
force = [0, 0.01, 0]
force_end = [0.02, 0, 0]
[[load]]
type = "sinusoid"
force = [0, 0, 0.01]
amplitude = [0.01, 0, 0]
period = 0.3
[[load]]
type = "wiener"
force = [0.001, 0, 0]
sigma = 0.02
seed = 77
[[load]]
type = "mass"
mass = 0.01
gravity = [0, -9.81, 0]
[[load]]
type = "contact"
force = [0, 0.02, 0]
t_on = 0.02
t_off = 0.1
[[load]]
type = "turning"
force = [0.02, 0, 0]
axis = [0, 1, 0]
rate = 1.5
ramp_amplitude = 0.3
ramp_period = 0.7
[[load]]
type = "distributed"
per_length = [0, 0.1, 0]
s_begin = 0.2
s_end = 0.8
[[load]]
type = "moving_distributed"
per_length = [0.1, 0, 0]
width = 0.3
from = 0.1
to = 0.7
[[load]]
type = "point_contact"
force = [0, 0.05, 0]
at = 0.3
to = 0.9
t_on = 0.05
t_off = 0.15
)");
  for (const std::string& text : texts) {
    const Scenario a = parse_scenario_toml(text, "a");
    const std::string written = format_scenario_toml(a);
    const Scenario b = parse_scenario_toml(written, "b");
    EXPECT_EQ(format_scenario_toml(b), written);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.samples, b.samples);
    EXPECT_EQ(a.dt, b.dt);
    EXPECT_EQ(a.sensors, b.sensors);
    EXPECT_EQ(a.noise_rms_3d, b.noise_rms_3d);
    EXPECT_EQ(a.noise_seed, b.noise_seed);
    EXPECT_EQ(a.orientations, b.orientations);
    EXPECT_EQ(a.orientation_noise_rms_3d, b.orientation_noise_rms_3d);
    const std::vector<Actuation> pa = a.path(), pb = b.path();
    ASSERT_EQ(pa.size(), pb.size()) << a.name;
    for (std::size_t k = 0; k < pa.size(); ++k) EXPECT_EQ((pa[k].q() - pb[k].q()).norm(), 0.0) << a.name;
    ASSERT_EQ(a.loads.size(), b.loads.size());
    for (std::size_t j = 0; j < a.loads.size(); ++j) {
      EXPECT_EQ(a.loads[j].index(), b.loads[j].index());
      LoadState sa, sb;
      sa.rng.seed(load_seed(a.loads[j]));
      sb.rng.seed(load_seed(b.loads[j]));
      for (long k = 0; k < 5; ++k) {
        const LoadSample at{0.05 * k, k, 5, 0.05, 0.2};
        Loads la, lb;
        EXPECT_EQ((apply_load(a.loads[j], at, sa, la) - apply_load(b.loads[j], at, sb, lb)).norm(), 0.0) << a.name;
        EXPECT_EQ(la.distributed_forces.size(), lb.distributed_forces.size());
      }
    }
  }
}
