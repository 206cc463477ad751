// ctrforce — options files (TOML): keys from the option tables (schema/options.hpp).
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/types.hpp"
#include "ctrforce/io/toml.hpp"
#include "ctrforce/pcs/types.hpp"

namespace ctrforce {

/// Set the field called `key` of `o` from a TOML node if the table has it; false if not.
/// Types are checked (an integer key takes an integer within range, a choice one of its
/// names); the value's rule is checked by validate() afterwards.
template <typename Options>
bool apply_toml_option(const std::vector<schema::Field<Options>>& fields, const std::string& key,
                       const toml::node& node, const std::string& where, Options& o) {
  const schema::Field<Options>* f = schema::find_field(fields, key);
  if (!f) return false;
  std::visit(
      [&](const auto& m) {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, schema::Choice<Options>>) {
          auto v = node.value<std::string>();
          for (std::size_t i = 0; v && i < m.names.size(); ++i)
            if (*v == m.names[i]) return m.set(o, static_cast<int>(i));
          std::string names;
          for (const auto& n : m.names) names += (names.empty() ? "\"" : ", \"") + n + "\"";
          throw InputError(where + ": key '" + key + "' must be one of " + names);
        } else if constexpr (std::is_same_v<M, bool Options::*>) {
          auto v = node.value<bool>();
          if (!v || !node.is_boolean()) throw InputError(where + ": key '" + key + "' must be true or false");
          o.*m = *v;
        } else if constexpr (std::is_same_v<M, double Options::*>) {
          auto v = node.value<double>();
          if (!v || !(node.is_floating_point() || node.is_integer()))
            throw InputError(where + ": key '" + key + "' must be a number");
          if (!std::isfinite(*v)) throw InputError(where + ": key '" + key + "' is not finite");
          o.*m = *v;
        } else {
          using T = std::remove_reference_t<decltype(o.*m)>;
          auto v = node.value<int64_t>();
          if (!v || !node.is_integer()) throw InputError(where + ": key '" + key + "' must be an integer");
          if (*v < std::numeric_limits<T>::min() || *v > std::numeric_limits<T>::max() ||
              !f->bound.holds(static_cast<double>(*v)))
            throw InputError(where + ": key '" + key + "' = " + std::to_string(*v) + " must be an integer " +
                             f->bound.describe());
          o.*m = static_cast<T>(*v);
        }
      },
      f->member);
  return true;
}

/// Observer and PCS parameters from a TOML file: every key of ObserverOptions::fields() and
/// PcsOptions::fields() is optional; unknown keys are errors naming the file and line.
CTRFORCE_INLINE void parse_observer_toml(const std::string& text, const std::string& source, ObserverOptions& obs,
                                         PcsOptions& pcs);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_OPTIONS_TOML)
CTRFORCE_INLINE void parse_observer_toml(const std::string& text, const std::string& source, ObserverOptions& obs,
                                         PcsOptions& pcs) {
  const toml::table root = detail::parse_toml(text, source);
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    const std::string where = detail::toml_where(source, node.source());
    if (!apply_toml_option(ObserverOptions::fields(), k, node, where, obs) &&
        !apply_toml_option(PcsOptions::fields(), k, node, where, pcs))
      throw InputError(where + ": unknown key '" + k + "' (see ctrforce estimate --print-config)");
  }
  obs.validate(source);
  pcs.validate(source);
}
#endif

/// The default estimator configuration as commented TOML (`ctrforce estimate --print-config`).
CTRFORCE_INLINE std::string default_observer_toml(const ObserverOptions& obs = {}, const PcsOptions& pcs = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_OPTIONS_TOML)
CTRFORCE_INLINE std::string default_observer_toml(const ObserverOptions& obs, const PcsOptions& pcs) {
  return "# observer (paper eq. 11-18)\n" + schema::toml_listing(ObserverOptions::fields(), obs) +
         "\n# PCS model (paper sec. 3)\n" + schema::toml_listing(PcsOptions::fields(), pcs);
}
#endif

}  // namespace ctrforce
