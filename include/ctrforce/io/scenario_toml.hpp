// ctrforce — the scenario file (TOML): path, loads, sensors, tracker noise.
#pragma once

#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string>

#include "ctrforce/core/config.hpp"
#include "ctrforce/io/lists.hpp"
#include "ctrforce/io/toml.hpp"
#include "ctrforce/simulation/scenario.hpp"

namespace ctrforce {

namespace detail {

/// LoadKeys over one [[load]] table; keys the kind did not read are errors.
class TomlLoadKeys final : public LoadKeys {
 public:
  TomlLoadKeys(const toml::table& t, std::string where) : t_(t), where_(std::move(where)) { used_.insert("type"); }
  Eigen::Vector3d vec3(const char* key, const Eigen::Vector3d& fallback) override;
  double number(const char* key, double fallback) override {
    used_.insert(key);
    return t_.get(key) ? toml_number(t_, key, where_) : fallback;
  }
  unsigned seed(const char* key, unsigned fallback) override;
  void reject_unused(const std::string& kind) const;

 private:
  const toml::table& t_;
  std::string where_;
  std::set<std::string> used_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SCENARIO_TOML)
CTRFORCE_INLINE Eigen::Vector3d TomlLoadKeys::vec3(const char* key, const Eigen::Vector3d& fallback) {
  used_.insert(key);
  const toml::node* n = t_.get(key);
  return n ? toml_vec3(*n, where_, key) : fallback;
}

CTRFORCE_INLINE unsigned TomlLoadKeys::seed(const char* key, unsigned fallback) {
  used_.insert(key);
  const toml::node* n = t_.get(key);
  if (!n) return fallback;
  auto v = n->value<int64_t>();
  if (!n->is_integer() || !v || *v < 0 || *v > 4294967295LL)
    throw InputError(where_ + ": key '" + key + "' must be an integer in [0, 4294967295]");
  return static_cast<unsigned>(*v);
}

CTRFORCE_INLINE void TomlLoadKeys::reject_unused(const std::string& kind) const {
  for (const auto& [key, value] : t_)
    if (!used_.count(std::string(key.str())))
      throw InputError(where_ + ": key '" + std::string(key.str()) + "' does not apply to load type '" + kind + "'");
}
#endif  // CTRFORCE_DEFINE_IO_SCENARIO_TOML

/// LoadWriter into one [[load]] table of a TOML stream.
class TomlLoadWriter final : public LoadWriter {
 public:
  explicit TomlLoadWriter(std::ostream& os) : os_(os) {}
  void vec3(const char* key, const Eigen::Vector3d& v) override {
    os_ << key << " = [" << v.x() << ", " << v.y() << ", " << v.z() << "]\n";
  }
  void number(const char* key, double value) override { os_ << key << " = " << value << '\n'; }
  void seed(const char* key, unsigned value) override { os_ << key << " = " << value << '\n'; }

 private:
  std::ostream& os_;
};

}  // namespace detail

/// Samples a scenario may ask for (a bound on memory and time before anything runs).
constexpr long long kMaxScenarioSamples = Scenario::kMaxSamples;

/// Parse a scenario (see scenarios/*.toml): path, loads, sensors, tracker noise.
CTRFORCE_INLINE Scenario parse_scenario_toml(const std::string& text, const std::string& source);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SCENARIO_TOML)
CTRFORCE_INLINE Scenario parse_scenario_toml(const std::string& text, const std::string& source) {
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
      sc.samples = static_cast<int>(detail::toml_integer(node, where, k, 2, kMaxScenarioSamples));
    } else if (k == "sensors") {
      sc.sensors = detail::toml_array(node, where, k);
    } else if (k == "noise_rms_3d") {
      sc.noise_rms_3d = detail::toml_number(root, k, source);
    } else if (k == "orientations") {
      if (!node.is_boolean()) throw InputError(where + ": key 'orientations' must be true or false");
      sc.orientations = *node.value<bool>();
    } else if (k == "orientation_noise_rms_3d") {
      sc.orientation_noise_rms_3d = detail::toml_number(root, k, source);
    } else if (k == "noise_rms" || k == "orientation_noise_rms") {
      throw InputError(where + ": key '" + k + "' is now '" + k + "_3d' (the 3-D RMS of the error per sensor)");
    } else if (k == "noise_seed") {
      sc.noise_seed = static_cast<unsigned>(detail::toml_integer(node, where, k, 0, 4294967295LL));
    } else if (k == "path") {
      const toml::table* t = node.as_table();
      if (!t) throw InputError(where + ": [path] must be a table");
      for (const auto& [pk, pn] : *t) {
        const std::string key2(pk.str());
        const std::string w2 = detail::toml_where(source, pn.source());
        if (key2 == "waypoints") {
          const toml::array* a = pn.as_array();
          if (!a) throw InputError(w2 + ": path.waypoints must be an array of arrays");
          for (const toml::node& wp : *a)
            sc.waypoints.push_back(to_vector(detail::toml_array(wp, w2, "path.waypoints")));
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
        auto type = (*t)["type"].value<std::string>();
        if (!type) throw InputError(w + ": missing key 'type' (" + load_kind_names() + ")");
        detail::TomlLoadKeys keys(*t, w);
        sc.loads.push_back(read_load(*type, keys, w));
        keys.reject_unused(*type);
      }
    } else {
      throw InputError(where + ": unknown key '" + k + "'");
    }
  }
  return sc;
}
#endif

/// The scenario file of `sc` (reads back to the same scenario; every key written).
CTRFORCE_INLINE std::string format_scenario_toml(const Scenario& sc, const std::string& header = "");
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_SCENARIO_TOML)
CTRFORCE_INLINE std::string format_scenario_toml(const Scenario& sc, const std::string& header) {
  std::ostringstream os = detail::toml_writer(header);
  const auto list = [&os](const auto& v) {
    os << '[';
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(v.size()); ++i) os << (i ? ", " : "") << v[i];
    os << ']';
  };
  os << "name = \"";
  for (char c : sc.name) os << (c == '"' || c == '\\' ? "\\" : "") << c;
  os << "\"\n";
  os << "samples = " << sc.samples << '\n';
  os << "dt = " << sc.dt << "\nsensors = ";
  list(sc.sensors);
  os << "\nnoise_rms_3d = " << sc.noise_rms_3d << "\nnoise_seed = " << sc.noise_seed
     << "\norientations = " << (sc.orientations ? "true" : "false")
     << "\norientation_noise_rms_3d = " << sc.orientation_noise_rms_3d << "\n\n[path]\nwaypoints = [";
  for (std::size_t k = 0; k < sc.waypoints.size(); ++k) {
    os << (k ? ", " : "");
    list(sc.waypoints[k]);
  }
  os << "]\n";
  if (sc.step.size()) {
    os << "step = ";
    list(sc.step);
    os << '\n';
  }
  for (const LoadSpec& load : sc.loads) {
    std::ostringstream keys;
    keys.precision(os.precision());
    detail::TomlLoadWriter w(keys);
    const std::string kind = write_load(load, w);
    os << "\n[[load]]\ntype = \"" << kind << "\"\n" << keys.str();
  }
  return os.str();
}
#endif

}  // namespace ctrforce
