// ctrforce — the robot file (TOML): tubes innermost first, optional sensors.
#pragma once

#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <string>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/io/toml.hpp"

namespace ctrforce {

/// Parse a robot description (docs/reference/file-formats.md, Robot file). `source` names the file in error messages.
CTRFORCE_INLINE Robot parse_robot_toml(const std::string& text, const std::string& source);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ROBOT_TOML)
CTRFORCE_INLINE Robot parse_robot_toml(const std::string& text, const std::string& source) {
  const toml::table root = detail::parse_toml(text, source);
  Robot robot;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k == "name") {
      if (!node.is_string()) throw InputError(source + ": key 'name' must be a string");
      robot.name = *node.value<std::string>();
    } else if (k != "tube" && k != "sensor") {
      throw InputError(source + ": unknown key '" + k + "' (expected name, [[tube]], [[sensor]])");
    }
  }
  const toml::array* tubes = root["tube"].as_array();
  if (!tubes || tubes->empty()) throw InputError(source + ": no [[tube]] entries (need at least one tube)");
  static const std::set<std::string> tube_keys = {"outer_diameter", "inner_diameter", "straight_length",
                                                  "curved_length",  "youngs_modulus", "shear_modulus",
                                                  "precurvature"};
  int index = 0;
  for (const toml::node& n : *tubes) {
    ++index;
    const toml::table* t = n.as_table();
    const std::string where = source + ": tube " + std::to_string(index);
    if (!t) throw InputError(where + ": must be a table");
    for (const auto& [key, value] : *t)
      if (!tube_keys.count(std::string(key.str())))
        throw InputError(where + ": unknown key '" + std::string(key.str()) + "'");
    Tube tube;
    tube.outer_diameter = detail::toml_number(*t, "outer_diameter", where);
    tube.inner_diameter = detail::toml_number(*t, "inner_diameter", where);
    tube.straight_length = detail::toml_number(*t, "straight_length", where);
    tube.curved_length = detail::toml_number(*t, "curved_length", where);
    tube.youngs_modulus = detail::toml_number(*t, "youngs_modulus", where);
    tube.shear_modulus = detail::toml_number(*t, "shear_modulus", where);
    tube.precurvature = detail::toml_number(*t, "precurvature", where);
    robot.tubes.push_back(tube);
  }
  if (const toml::node* s = root.get("sensor")) {
    const toml::array* sensors = s->as_array();
    if (!sensors) throw InputError(source + ": 'sensor' must be an array of tables [[sensor]]");
    int k = 0;
    for (const toml::node& n : *sensors) {
      ++k;
      const std::string where = source + ": sensor " + std::to_string(k);
      const toml::table* t = n.as_table();
      if (!t) throw InputError(where + ": must be a table");
      for (const auto& [key, value] : *t)
        if (key.str() != "fraction") throw InputError(where + ": unknown key '" + std::string(key.str()) + "'");
      robot.sensor_fractions.push_back(detail::toml_number(*t, "fraction", where));
    }
  }
  robot.validate(source);
  return robot;
}
#endif

CTRFORCE_INLINE Robot load_robot(const std::string& path);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ROBOT_TOML)
CTRFORCE_INLINE Robot load_robot(const std::string& path) { return parse_robot_toml(read_text_file(path), path); }
#endif

/// The robot file for `robot`, round-trip exact (17 significant digits); `header` lines become
/// comments at the top (ctrforce calibrate names its data and fit there).
CTRFORCE_INLINE std::string format_robot_toml(const Robot& robot, const std::string& header = "");
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_ROBOT_TOML)
CTRFORCE_INLINE std::string format_robot_toml(const Robot& robot, const std::string& header) {
  std::ostringstream os = detail::toml_writer(header);
  os << "name = \"";
  for (char c : robot.name) os << (c == '"' || c == '\\' ? "\\" : "") << c;
  os << "\"\n";
  for (const Tube& t : robot.tubes)
    os << "\n[[tube]]\nouter_diameter = " << t.outer_diameter << "\ninner_diameter = " << t.inner_diameter
       << "\nstraight_length = " << t.straight_length << "\ncurved_length = " << t.curved_length
       << "\nyoungs_modulus = " << t.youngs_modulus << "\nshear_modulus = " << t.shear_modulus
       << "\nprecurvature = " << t.precurvature << '\n';
  for (double f : robot.sensor_fractions) os << "\n[[sensor]]\nfraction = " << f << '\n';
  return os.str();
}
#endif

}  // namespace ctrforce
