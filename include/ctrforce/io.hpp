// ctrforce — file formats (DESIGN §2): robot TOML in; shape CSV out.
#pragma once

#include <cmath>
#include <cstdlib>
#include <vector>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <set>
#include <sstream>
#include <string>

#include <toml++/toml.h>

#include "ctrforce/errors.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce {

namespace detail {

inline std::string toml_where(const std::string& file, const toml::source_region& src) {
  std::ostringstream os;
  os << file;
  if (src.begin.line) os << ':' << src.begin.line;
  return os.str();
}

/// A finite number from a TOML table entry; integers are accepted as numbers.
inline double toml_number(const toml::table& t, const std::string& key, const std::string& where) {
  const toml::node* node = t.get(key);
  if (!node) throw InputError(where + ": missing key '" + key + "'");
  if (auto v = node->value<double>()) {
    if (!std::isfinite(*v)) throw InputError(where + ": key '" + key + "' is not finite");
    return *v;
  }
  throw InputError(where + ": key '" + key + "' must be a number");
}

}  // namespace detail

/// Parse a robot description (DESIGN §2). `source` names the file in error messages.
inline Robot parse_robot_toml(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ':' << e.source().begin.line << ": TOML syntax error: " << e.description();
    throw InputError(os.str());
  }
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
                                                  "curved_length", "youngs_modulus", "shear_modulus",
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

inline std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline Robot load_robot(const std::string& path) { return parse_robot_toml(read_text_file(path), path); }

/// Parse a comma-separated list of finite numbers ("0.1,0.2"). `what` names the option or
/// field in the error; `expected` >= 0 enforces the count.
inline std::vector<double> parse_number_list(const std::string& text, const std::string& what, int expected = -1) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t\r");
    item = b == std::string::npos ? std::string() : item.substr(b, e - b + 1);
    char* end = nullptr;
    const double v = item.empty() ? 0.0 : std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size())
      throw InputError(what + ": '" + item + "' is not a number (in '" + text + "')");
    if (!std::isfinite(v)) throw InputError(what + ": '" + item + "' is not finite");
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (expected >= 0 && static_cast<int>(out.size()) != expected)
    throw InputError(what + ": expected " + std::to_string(expected) + " values, got " + std::to_string(out.size()) +
                     " (in '" + text + "')");
  return out;
}

inline Eigen::VectorXd to_vector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

/// Shape CSV (DESIGN §2): `s,x,y,z`, full double precision.
template <typename ResultT>
void write_shape_csv(std::ostream& os, const ResultT& r) {
  os << "s,x,y,z\n" << std::setprecision(12);
  for (Eigen::Index k = 0; k < r.s.size(); ++k)
    os << r.s(k) << ',' << r.position(0, k) << ',' << r.position(1, k) << ',' << r.position(2, k) << '\n';
}

}  // namespace ctrforce
