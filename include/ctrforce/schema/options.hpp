// ctrforce — one table per options struct: each field's name, type, rule, unit and meaning.
// The table drives validation, the TOML reader, the Python bindings' docstrings and the
// generated options reference (docs/options.md, `ctrforce estimate --print-config`), so an
// option is declared once.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce::schema {

/// A field whose value is one of named choices (an enum).
template <typename Options>
struct Choice {
  std::vector<std::string> names;
  std::function<int(const Options&)> get;
  std::function<void(Options&, int)> set;
};

/// Allowed values of a number: min < v (or <=) and v < max (or <=).
struct Bound {
  double min = -std::numeric_limits<double>::infinity();
  bool min_inclusive = true;
  double max = std::numeric_limits<double>::infinity();
  bool max_inclusive = true;
  bool zero_allowed = false;  ///< 0 holds too (a sentinel such as "learned")

  static Bound positive() { return {0.0, false}; }
  static Bound non_negative() { return {0.0, true}; }
  static Bound at_least(double v) { return {v, true}; }
  static Bound open(double lo, double hi) { return {lo, false, hi, false}; }
  static Bound closed(double lo, double hi) { return {lo, true, hi, true}; }
  /// Up to max (inclusive): keeps resources bounded (pieces, iterations).
  Bound up_to(double v) const;
  /// This range or exactly 0.
  Bound or_zero() const {
    Bound b = *this;
    b.zero_allowed = true;
    return b;
  }

  bool holds(double v) const {
    if (!std::isfinite(v)) return false;
    if (zero_allowed && v == 0.0) return true;
    return (min_inclusive ? v >= min : v > min) && (max_inclusive ? v <= max : v < max);
  }
  std::string describe() const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCHEMA_OPTIONS)
CTRFORCE_INLINE Bound Bound::up_to(double v) const {
  Bound b = *this;
  b.max = v;
  b.max_inclusive = true;
  return b;
}

CTRFORCE_INLINE std::string Bound::describe() const {
  std::ostringstream os;
  os.precision(6);
  if (zero_allowed) os << "0 or ";
  const bool lo = std::isfinite(min), hi = std::isfinite(max);
  if (lo && hi)
    os << "in " << (min_inclusive ? '[' : '(') << min << ", " << max << (max_inclusive ? ']' : ')');
  else if (lo)
    os << (min_inclusive ? ">= " : "> ") << min;
  else if (hi)
    os << (max_inclusive ? "<= " : "< ") << max;
  else
    os << "finite";
  return os.str();
}
#endif  // CTRFORCE_DEFINE_SCHEMA_OPTIONS

template <typename Options>
struct Field {
  using Member = std::variant<double Options::*, int Options::*, long Options::*, bool Options::*, Choice<Options>>;
  std::string name;
  Member member;
  Bound bound;
  std::string unit;  ///< SI unit, "" if dimensionless
  std::string doc;

  bool is_real() const { return std::holds_alternative<double Options::*>(member); }
  bool is_integer() const {
    return std::holds_alternative<int Options::*>(member) || std::holds_alternative<long Options::*>(member);
  }
  bool is_bool() const { return std::holds_alternative<bool Options::*>(member); }
  bool is_choice() const { return std::holds_alternative<Choice<Options>>(member); }
  const char* type_name() const {
    return is_real() ? "number" : is_integer() ? "integer" : is_bool() ? "bool" : "string";
  }

  /// The value as TOML text ("0.5", "40", "true", "\"state\"").
  std::string format(const Options& o) const {
    std::ostringstream os;
    os.precision(10);
    std::visit(
        [&](const auto& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<M, Choice<Options>>)
            os << '"' << m.names.at(m.get(o)) << '"';
          else if constexpr (std::is_same_v<M, bool Options::*>)
            os << (o.*m ? "true" : "false");
          else
            os << o.*m;
        },
        member);
    return os.str();
  }

  /// Throws InputError naming `source`, the field, the value and the rule.
  void check(const Options& o, const std::string& source) const {
    std::visit(
        [&](const auto& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<M, Choice<Options>>) {
            const int v = m.get(o);
            if (v < 0 || v >= static_cast<int>(m.names.size()))
              throw InputError(source + ": " + name + " has an invalid value");
          } else if constexpr (!std::is_same_v<M, bool Options::*>) {
            const double v = static_cast<double>(o.*m);
            if (!bound.holds(v)) {
              std::ostringstream os;
              os << source << ": " << name << " = " << v << " must be " << (is_integer() ? "an integer " : "a number ")
                 << bound.describe();
              throw InputError(os.str());
            }
          }
        },
        member);
  }
};

template <typename Options>
void validate_fields(const Options& o, const std::vector<Field<Options>>& fields, const std::string& source) {
  for (const auto& f : fields) f.check(o, source);
}

template <typename Options>
const Field<Options>* find_field(const std::vector<Field<Options>>& fields, const std::string& name) {
  for (const auto& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

/// Set a choice field by one of its names; InputError naming `where` and the names otherwise.
template <typename Options>
void set_choice(const std::vector<Field<Options>>& fields, const std::string& key, const std::string& value,
                const std::string& where, Options& o) {
  const Field<Options>* f = find_field(fields, key);
  if (!f || !f->is_choice()) throw InputError(where + ": '" + key + "' is not a choice option");
  const auto& c = std::get<Choice<Options>>(f->member);
  std::string names;
  for (std::size_t i = 0; i < c.names.size(); ++i) {
    if (c.names[i] == value) return c.set(o, static_cast<int>(i));
    names += (names.empty() ? "" : ", ") + c.names[i];
  }
  throw InputError(where + ": '" + value + "' is not one of " + names);
}

/// Markdown table of a field table with the defaults of `defaults`.
template <typename Options>
std::string markdown_table(const std::vector<Field<Options>>& fields, const Options& defaults = {}) {
  std::ostringstream os;
  os << "| key | type | default | allowed | unit | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& f : fields) {
    std::string allowed;
    if (f.is_choice()) {
      for (const auto& n : std::get<Choice<Options>>(f.member).names)
        allowed += (allowed.empty() ? "" : ", ") + ("`" + n + "`");
    } else if (f.is_bool()) {
      allowed = "`true`, `false`";
    } else {
      allowed = f.bound.describe();
    }
    os << "| `" << f.name << "` | " << f.type_name() << " | `" << f.format(defaults) << "` | " << allowed << " | "
       << (f.unit.empty() ? "-" : f.unit) << " | " << f.doc << " |\n";
  }
  return os.str();
}

/// Commented TOML with every key at the values of `o`.
template <typename Options>
std::string toml_listing(const std::vector<Field<Options>>& fields, const Options& o) {
  std::ostringstream os;
  for (const auto& f : fields)
    os << "# " << f.doc << (f.unit.empty() ? "" : " [" + f.unit + "]") << "\n"
       << f.name << " = " << f.format(o) << "\n";
  return os.str();
}

}  // namespace ctrforce::schema
