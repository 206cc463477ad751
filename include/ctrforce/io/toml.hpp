// ctrforce — TOML reading helpers: errors name the file, line and key; files read whole.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <toml++/toml.h>
#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"

namespace ctrforce {

namespace detail {

CTRFORCE_INLINE std::string toml_where(const std::string& file, const toml::source_region& src);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE std::string toml_where(const std::string& file, const toml::source_region& src) {
  std::ostringstream os;
  os << file;
  if (src.begin.line) os << ':' << src.begin.line;
  return os.str();
}
#endif

/// Parse TOML text; a syntax error becomes an InputError naming `source` and the line.
CTRFORCE_INLINE toml::table parse_toml(const std::string& text, const std::string& source);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ':' << e.source().begin.line << ": TOML syntax error: " << e.description();
    throw InputError(os.str());
  }
}
#endif

/// A finite number from a TOML table entry; integers are accepted as numbers.
CTRFORCE_INLINE double toml_number(const toml::table& t, const std::string& key, const std::string& where);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE double toml_number(const toml::table& t, const std::string& key, const std::string& where) {
  const toml::node* node = t.get(key);
  if (!node) throw InputError(where + ": missing key '" + key + "'");
  if (auto v = node->value<double>()) {
    if (!std::isfinite(*v)) throw InputError(where + ": key '" + key + "' is not finite");
    return *v;
  }
  throw InputError(where + ": key '" + key + "' must be a number");
}
#endif

}  // namespace detail

namespace detail {

/// An integer in [lo, hi] (checked before narrowing).
CTRFORCE_INLINE long long toml_integer(const toml::node& node, const std::string& where, const std::string& key,
                                       long long lo, long long hi);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE long long toml_integer(const toml::node& node, const std::string& where, const std::string& key,
                                       long long lo, long long hi) {
  auto v = node.value<int64_t>();
  if (!node.is_integer() || !v) throw InputError(where + ": key '" + key + "' must be an integer");
  if (*v < lo || *v > hi)
    throw InputError(where + ": key '" + key + "' = " + std::to_string(*v) + " must be in [" + std::to_string(lo) +
                     ", " + std::to_string(hi) + "]");
  return *v;
}
#endif

CTRFORCE_INLINE std::vector<double> toml_array(const toml::node& node, const std::string& where, const std::string& key,
                                               int expected = -1);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE std::vector<double> toml_array(const toml::node& node, const std::string& where, const std::string& key,
                                               int expected) {
  const toml::array* a = node.as_array();
  if (!a) throw InputError(where + ": key '" + key + "' must be an array of numbers");
  std::vector<double> out;
  for (const toml::node& x : *a) {
    auto v = x.value<double>();
    if (!v || !std::isfinite(*v)) throw InputError(where + ": key '" + key + "' must hold finite numbers");
    out.push_back(*v);
  }
  if (expected >= 0 && static_cast<int>(out.size()) != expected)
    throw InputError(where + ": key '" + key + "' needs " + std::to_string(expected) + " values, got " +
                     std::to_string(out.size()));
  return out;
}
#endif

CTRFORCE_INLINE Eigen::Vector3d toml_vec3(const toml::node& node, const std::string& where, const std::string& key);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE Eigen::Vector3d toml_vec3(const toml::node& node, const std::string& where, const std::string& key) {
  const auto v = toml_array(node, where, key, 3);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}
#endif

/// A stream for writing TOML that reads back exactly (17 significant digits), starting with
/// `header`'s lines as comments.
CTRFORCE_INLINE std::ostringstream toml_writer(const std::string& header);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE std::ostringstream toml_writer(const std::string& header) {
  std::ostringstream os;
  os << std::setprecision(std::numeric_limits<double>::max_digits10);
  std::istringstream lines(header);
  for (std::string line; std::getline(lines, line);) os << "# " << line << '\n';
  return os;
}
#endif

}  // namespace detail

/// Throws InputError unless `path` names something a file can be read from (a directory opens
/// as an empty stream on Linux, and would read as "no [[tube]] entries" or "empty log").
CTRFORCE_INLINE void check_input_file(const std::string& path);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE void check_input_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, not a file");
}
#endif

CTRFORCE_INLINE std::string read_text_file(const std::string& path);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TOML)
CTRFORCE_INLINE std::string read_text_file(const std::string& path) {
  check_input_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
#endif

}  // namespace ctrforce
