// ctrforce — file formats (DESIGN §2): robot TOML in; shape CSV out.
#pragma once

#include <cmath>
#include <cstdlib>
#include <istream>
#include <map>
#include <vector>
#include <fstream>
#include <iomanip>
#include <ostream>
#include <set>
#include <sstream>
#include <string>

#include <toml++/toml.h>

#include "ctrforce/errors.hpp"
#include "ctrforce/observer.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/simulate.hpp"

namespace ctrforce {

namespace detail {

inline std::string toml_where(const std::string& file, const toml::source_region& src) {
  std::ostringstream os;
  os << file;
  if (src.begin.line) os << ':' << src.begin.line;
  return os.str();
}

/// Parse TOML text; a syntax error becomes an InputError naming `source` and the line.
inline toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ':' << e.source().begin.line << ": TOML syntax error: " << e.description();
    throw InputError(os.str());
  }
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

/// Force or sensor locations as fractions of beta_1: "tip" -> {1}; an integer N -> k/N,
/// k = 1..N (N equally spaced points ending at the tip); else a list "f1,f2,..".
inline std::vector<double> parse_locations(const std::string& spec, const std::string& what) {
  if (spec == "tip") return {1.0};
  const bool integer = !spec.empty() && spec.find_first_not_of("0123456789") == std::string::npos;
  if (integer) {
    const long n = std::strtol(spec.c_str(), nullptr, 10);
    if (n < 1 || n > 1000) throw InputError(what + ": " + spec + " points: need 1..1000");
    std::vector<double> f;
    for (long k = 1; k <= n; ++k) f.push_back(double(k) / double(n));
    return f;
  }
  std::vector<double> f = parse_number_list(spec, what);
  for (double v : f)
    if (!(v > 0.0 && v <= 1.0)) throw InputError(what + ": fraction " + Robot::num(v) + " must be in (0, 1]");
  return f;
}

/// Observer and PCS parameters from a TOML file (all keys optional; unknown keys are errors).
inline void parse_observer_toml(const std::string& text, const std::string& source, ObserverOptions& obs, PcsOptions& pcs) {
  const toml::table root = detail::parse_toml(text, source);
  const std::map<std::string, double*> numbers = {
      {"gamma", &obs.gamma}, {"pi", &obs.pi}, {"omega_F", &obs.omega_F}, {"theta", &obs.theta},
      {"state_switch_force", &obs.state_switch_force}, {"position_noise", &obs.position_noise},
      {"torsion_scale", &obs.torsion_scale}, {"force_scale", &obs.force_scale}, {"default_dt", &obs.default_dt},
      {"max_force_step", &obs.max_force_step}, {"force_regularization", &obs.force_regularization},
      {"force_damping", &obs.force_damping}, {"force_damping_innovation", &obs.force_damping_innovation},
      {"fixed_point_tolerance", &pcs.fixed_point_tolerance}};
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    const std::string where = detail::toml_where(source, node.source());
    if (auto it = numbers.find(k); it != numbers.end()) {
      *it->second = detail::toml_number(root, k, source);
    } else if (k == "dwell_samples" || k == "pieces_per_section") {
      auto v = node.value<int64_t>();
      if (!v || !node.is_integer()) throw InputError(where + ": key '" + k + "' must be an integer");
      (k == "dwell_samples" ? obs.dwell_samples : pcs.pieces_per_section) = static_cast<int>(*v);
    } else if (k == "switching") {
      auto v = node.value<std::string>();
      if (!v || (*v != "dwell" && *v != "state"))
        throw InputError(where + ": key 'switching' must be \"dwell\" or \"state\"");
      obs.switching = *v == "dwell" ? Switching::Dwell : Switching::State;
    } else if (k == "midpoint" || k == "adaptive_force_step") {
      auto v = node.value<bool>();
      if (!v) throw InputError(where + ": key '" + k + "' must be true or false");
      (k == "midpoint" ? pcs.midpoint : obs.adaptive_force_step) = *v;
    } else {
      throw InputError(where + ": unknown key '" + k + "'");
    }
  }
  obs.validate(source);
  pcs.validate();
}

/// One row of a tracker log (DESIGN §2).
struct TrackerSample {
  double t = 0.0;
  Actuation q;
  Eigen::Matrix3Xd positions;  ///< (3, NS) measured sensor positions, base frame, m
  long line = 0;               ///< 1-based line number in the log
};

/// Streaming reader of tracker logs: header required, columns by name, extra columns ignored.
/// Every malformed row is an InputError naming the file and line.
class TrackerLogReader {
 public:
  TrackerLogReader(std::istream& in, std::string source, const Robot& robot, int sensors)
      : in_(in), source_(std::move(source)), robot_(robot), sensors_(sensors) {
    std::string header;
    if (!next_line(header)) throw InputError(source_ + ": empty log (a header row is required)");
    const auto names = split(header);
    std::map<std::string, int> index;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (index.count(names[i])) throw InputError(where() + ": duplicate column '" + names[i] + "'");
      index[names[i]] = static_cast<int>(i);
    }
    columns_ = static_cast<int>(names.size());
    const int n = robot.tube_count();
    std::vector<std::string> want{"t"};
    for (int i = 1; i <= n; ++i) want.push_back("alpha_" + std::to_string(i));
    for (int i = 1; i <= n; ++i) want.push_back("beta_" + std::to_string(i));
    for (int k = 1; k <= sensors; ++k)
      for (const char* c : {"x_", "y_", "z_"}) want.push_back(c + std::to_string(k));
    for (const auto& w : want) {
      auto it = index.find(w);
      if (it == index.end())
        throw InputError(where() + ": missing column '" + w + "' (need t, alpha_1..alpha_" + std::to_string(n) +
                         ", beta_1..beta_" + std::to_string(n) + " and x_k,y_k,z_k for " + std::to_string(sensors) +
                         " sensor(s))");
      want_index_.push_back(it->second);
      want_name_.push_back(w);
    }
  }

  /// Next sample; false at the end of the log.
  bool next(TrackerSample& out) {
    std::string text;
    do {
      if (!next_line(text)) return false;
    } while (text.find_first_not_of(" \t\r") == std::string::npos);  // blank lines carry no row
    const auto fields = split(text);
    if (static_cast<int>(fields.size()) != columns_)
      throw InputError(where() + ": expected " + std::to_string(columns_) + " fields, got " + std::to_string(fields.size()));
    std::vector<double> v(want_index_.size());
    for (std::size_t j = 0; j < want_index_.size(); ++j) {
      const std::string& f = fields[want_index_[j]];
      char* end = nullptr;
      const double x = f.empty() ? 0.0 : std::strtod(f.c_str(), &end);
      if (f.empty() || end != f.c_str() + f.size())
        throw InputError(where() + ": column '" + want_name_[j] + "': '" + f + "' is not a number");
      if (!std::isfinite(x)) throw InputError(where() + ": column '" + want_name_[j] + "' is not finite");
      v[j] = x;
    }
    const int n = robot_.tube_count();
    out.t = v[0];
    if (have_previous_ && out.t < previous_t_)
      throw InputError(where() + ": time " + Robot::num(out.t) + " goes backwards (previous row " + Robot::num(previous_t_) + ")");
    out.q = Actuation(Eigen::Map<const Eigen::VectorXd>(v.data() + 1, n), Eigen::Map<const Eigen::VectorXd>(v.data() + 1 + n, n));
    out.q.validate(robot_, where());
    out.positions = Eigen::Map<const Eigen::Matrix3Xd>(v.data() + 1 + 2 * n, 3, sensors_);
    out.line = line_;
    previous_t_ = out.t;
    have_previous_ = true;
    return true;
  }

  std::string where() const { return source_ + ":" + std::to_string(line_); }

 private:
  bool next_line(std::string& text) {
    if (!std::getline(in_, text)) return false;
    ++line_;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    return true;
  }
  static std::vector<std::string> split(const std::string& text) {
    std::vector<std::string> out;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = text.find(',', start);
      std::string f = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      const auto b = f.find_first_not_of(" \t"), e = f.find_last_not_of(" \t");
      out.push_back(b == std::string::npos ? std::string() : f.substr(b, e - b + 1));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    return out;
  }

  std::istream& in_;
  std::string source_;
  const Robot& robot_;
  int sensors_ = 0, columns_ = 0;
  long line_ = 0;
  std::vector<int> want_index_;
  std::vector<std::string> want_name_;
  double previous_t_ = 0.0;
  bool have_previous_ = false;
};

/// Estimates CSV header (DESIGN §2): t, fx_k, fy_k, fz_k..., tip_x, tip_y, tip_z, residual.
inline void write_estimates_header(std::ostream& os, int forces) {
  os << 't';
  for (int k = 1; k <= forces; ++k) os << ",fx_" << k << ",fy_" << k << ",fz_" << k;
  os << ",tip_x,tip_y,tip_z,residual\n";
}

inline void write_estimate_row(std::ostream& os, const Estimate& e) {
  os << std::setprecision(12) << e.t;
  for (Eigen::Index k = 0; k < e.forces.cols(); ++k)
    os << ',' << e.forces(0, k) << ',' << e.forces(1, k) << ',' << e.forces(2, k);
  os << ',' << e.tip.x() << ',' << e.tip.y() << ',' << e.tip.z() << ',' << e.residual << '\n';
}

/// Long-form shapes (`t,s,x,y,z`), one block of rows per sample.
template <typename ShapeT>
void write_shape_rows(std::ostream& os, double t, const ShapeT& shape) {
  os << std::setprecision(12);
  for (Eigen::Index k = 0; k < shape.s.size(); ++k)
    os << t << ',' << shape.s(k) << ',' << shape.position(0, k) << ',' << shape.position(1, k) << ','
       << shape.position(2, k) << '\n';
}

namespace detail {

inline std::vector<double> toml_array(const toml::node& node, const std::string& where, const std::string& key, int expected = -1) {
  const toml::array* a = node.as_array();
  if (!a) throw InputError(where + ": key '" + key + "' must be an array of numbers");
  std::vector<double> out;
  for (const toml::node& x : *a) {
    auto v = x.value<double>();
    if (!v || !std::isfinite(*v)) throw InputError(where + ": key '" + key + "' must hold finite numbers");
    out.push_back(*v);
  }
  if (expected >= 0 && static_cast<int>(out.size()) != expected)
    throw InputError(where + ": key '" + key + "' needs " + std::to_string(expected) + " values, got " + std::to_string(out.size()));
  return out;
}

inline Eigen::Vector3d toml_vec3(const toml::node& node, const std::string& where, const std::string& key) {
  const auto v = toml_array(node, where, key, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

}  // namespace detail

/// Parse a scenario (see scenarios/*.toml): path, loads, sensors, tracker noise.
inline Scenario parse_scenario_toml(const std::string& text, const std::string& source) {
  const toml::table root = detail::parse_toml(text, source);
  Scenario sc;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    const std::string where = detail::toml_where(source, node.source());
    if (k == "name") {
      if (!node.is_string()) throw InputError(where + ": key 'name' must be a string");
      sc.name = *node.value<std::string>();
    } else if (k == "dt") {
      sc.dt = detail::toml_number(root, k, source);
    } else if (k == "samples") {
      if (!node.is_integer()) throw InputError(where + ": key 'samples' must be an integer");
      sc.samples = static_cast<int>(*node.value<int64_t>());
    } else if (k == "sensors") {
      sc.sensors = detail::toml_array(node, where, k);
    } else if (k == "noise_rms") {
      sc.noise_rms = detail::toml_number(root, k, source);
    } else if (k == "noise_seed") {
      if (!node.is_integer()) throw InputError(where + ": key 'noise_seed' must be an integer");
      sc.noise_seed = static_cast<unsigned>(*node.value<int64_t>());
    } else if (k == "path") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(where + ": [path] must be a table");
      for (const auto& [pk, pn] : *t) {
        const std::string key2(pk.str());
        const std::string w2 = detail::toml_where(source, pn.source());
        if (key2 == "waypoints") {
          const toml::array* a = pn.as_array();
          if (!a) throw InputError(w2 + ": path.waypoints must be an array of arrays");
          for (const toml::node& wp : *a) sc.waypoints.push_back(to_vector(detail::toml_array(wp, w2, "path.waypoints")));
        } else if (key2 == "step") {
          sc.step = to_vector(detail::toml_array(pn, w2, "path.step"));
        } else {
          throw InputError(w2 + ": unknown key 'path." + key2 + "' (expected waypoints, step)");
        }
      }
    } else if (k == "load") {
      const toml::array* a = node.as_array();
      if (!a) throw InputError(where + ": 'load' must be an array of tables [[load]]");
      int index = 0;
      for (const toml::node& ln : *a) {
        ++index;
        const toml::table* t = ln.as_table();
        const std::string w = source + ": load " + std::to_string(index);
        if (!t) throw InputError(w + ": must be a table");
        LoadSpec l;
        auto type = (*t)["type"].value<std::string>();
        if (!type) throw InputError(w + ": missing key 'type' (tip, wiener, sinusoid, ramp, distributed, mass)");
        const std::map<std::string, LoadSpec::Kind> kinds = {
            {"tip", LoadSpec::Kind::Tip}, {"wiener", LoadSpec::Kind::Wiener}, {"sinusoid", LoadSpec::Kind::Sinusoid},
            {"ramp", LoadSpec::Kind::Ramp}, {"distributed", LoadSpec::Kind::Distributed}, {"mass", LoadSpec::Kind::Mass}};
        if (!kinds.count(*type)) throw InputError(w + ": unknown type '" + *type + "' (tip, wiener, sinusoid, ramp, distributed, mass)");
        l.kind = kinds.at(*type);
        for (const auto& [lk, lv] : *t) {
          const std::string key3(lk.str());
          if (key3 == "type") continue;
          if (key3 == "force") l.force = detail::toml_vec3(lv, w, key3);
          else if (key3 == "force_end") l.force_end = detail::toml_vec3(lv, w, key3);
          else if (key3 == "amplitude") l.amplitude = detail::toml_vec3(lv, w, key3);
          else if (key3 == "per_length") l.per_length = detail::toml_vec3(lv, w, key3);
          else if (key3 == "gravity") l.gravity = detail::toml_vec3(lv, w, key3);
          else if (key3 == "period") l.period = detail::toml_number(*t, key3, w);
          else if (key3 == "sigma") l.sigma = detail::toml_number(*t, key3, w);
          else if (key3 == "mass") l.mass = detail::toml_number(*t, key3, w);
          else if (key3 == "s_begin") l.s_begin_fraction = detail::toml_number(*t, key3, w);
          else if (key3 == "s_end") l.s_end_fraction = detail::toml_number(*t, key3, w);
          else if (key3 == "seed" && lv.is_integer()) l.seed = static_cast<unsigned>(*lv.value<int64_t>());
          else throw InputError(w + ": unknown key '" + key3 + "'");
        }
        sc.loads.push_back(l);
      }
    } else {
      throw InputError(where + ": unknown key '" + k + "'");
    }
  }
  return sc;
}

/// Simulated log (DESIGN §2 columns + ground truth): t, alpha_i, beta_i, x_k,y_k,z_k, then
/// true_fx,true_fy,true_fz (resultant of all loads), true_tip_x..z, true_x_k,true_y_k,true_z_k.
inline void write_simulated_header(std::ostream& os, int tubes, int sensors) {
  os << 't';
  for (int i = 1; i <= tubes; ++i) os << ",alpha_" << i;
  for (int i = 1; i <= tubes; ++i) os << ",beta_" << i;
  for (int k = 1; k <= sensors; ++k) os << ",x_" << k << ",y_" << k << ",z_" << k;
  os << ",true_fx,true_fy,true_fz,true_tip_x,true_tip_y,true_tip_z";
  for (int k = 1; k <= sensors; ++k) os << ",true_x_" << k << ",true_y_" << k << ",true_z_" << k;
  os << '\n';
}

inline void write_simulated_row(std::ostream& os, const SimulatedSample& s) {
  os << std::setprecision(15) << s.t;
  for (Eigen::Index i = 0; i < s.q.alpha.size(); ++i) os << ',' << s.q.alpha(i);
  for (Eigen::Index i = 0; i < s.q.beta.size(); ++i) os << ',' << s.q.beta(i);
  for (Eigen::Index k = 0; k < s.measured.cols(); ++k) os << ',' << s.measured(0, k) << ',' << s.measured(1, k) << ',' << s.measured(2, k);
  os << ',' << s.true_force.x() << ',' << s.true_force.y() << ',' << s.true_force.z();
  os << ',' << s.true_tip.x() << ',' << s.true_tip.y() << ',' << s.true_tip.z();
  for (Eigen::Index k = 0; k < s.true_sensors.cols(); ++k)
    os << ',' << s.true_sensors(0, k) << ',' << s.true_sensors(1, k) << ',' << s.true_sensors(2, k);
  os << '\n';
}

/// Shape CSV (DESIGN §2): `s,x,y,z`, full double precision.
template <typename ResultT>
void write_shape_csv(std::ostream& os, const ResultT& r) {
  os << "s,x,y,z\n" << std::setprecision(12);
  for (Eigen::Index k = 0; k < r.s.size(); ++k)
    os << r.s(k) << ',' << r.position(0, k) << ',' << r.position(1, k) << ',' << r.position(2, k) << '\n';
}

}  // namespace ctrforce
