// ctrforce — one CSV column schema: a list of (name, value of a row) from which the header and
// every row are written, so a new output column is one line where its schema is built.
#pragma once

#include <charconv>
#include <cmath>
#include <functional>
#include <iomanip>
#include <ostream>
#include <string>
#include <vector>

#include "ctrforce/core/config.hpp"

namespace ctrforce {

template <typename Row>
class CsvColumns {
 public:
  using Value = std::function<double(const Row&)>;
  using Text = std::function<const char*(const Row&)>;
  CsvColumns& add(std::string name, Value value) {
    columns_.push_back({std::move(name), std::move(value), {}});
    return *this;
  }
  /// A column of words (e.g. a status) instead of numbers.
  CsvColumns& add_text(std::string name, Text text) {
    columns_.push_back({std::move(name), {}, std::move(text)});
    return *this;
  }
  /// `prefix_x_y_z("tip_")` style triples: name + {x, y, z} with value(row, c).
  CsvColumns& add_xyz(const std::string& prefix, const std::string& suffix,
                      std::function<double(const Row&, int)> value) {
    const char* axes[] = {"x", "y", "z"};
    for (int c = 0; c < 3; ++c) add(prefix + axes[c] + suffix, [value, c](const Row& r) { return value(r, c); });
    return *this;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& c : columns_) out.push_back(c.name);
    return out;
  }
  void write_header(std::ostream& os) const {
    for (std::size_t j = 0; j < columns_.size(); ++j) os << (j ? "," : "") << columns_[j].name;
    os << '\n';
  }
  /// `precision` significant digits; 0: the shortest text that reads back to the same double.
  void write_row(std::ostream& os, const Row& row, int precision) const {
    if (precision > 0) os << std::setprecision(precision);
    for (std::size_t j = 0; j < columns_.size(); ++j) {
      os << (j ? "," : "");
      if (columns_[j].text)
        os << columns_[j].text(row);
      else if (precision > 0)
        os << columns_[j].value(row);
      else
        write_shortest(os, columns_[j].value(row));
    }
    os << '\n';
  }
  static void write_shortest(std::ostream& os, double v) {
    if (std::isnan(v)) {
      os << "nan";  // never "-nan": readers take nan as a missing value
      return;
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    os.write(buf, r.ptr - buf);
  }

 private:
  struct Column {
    std::string name;
    Value value;
    Text text;
  };
  std::vector<Column> columns_;
};

/// The input columns of a tracker log (docs/reference/file-formats.md, Tracker log: t, alpha_i, beta_i, x_k, y_k, z_k).
CTRFORCE_INLINE std::vector<std::string> tracker_log_columns(int tubes, int sensors);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_CSV_COLUMNS)
CTRFORCE_INLINE std::vector<std::string> tracker_log_columns(int tubes, int sensors) {
  std::vector<std::string> want{"t"};
  for (int i = 1; i <= tubes; ++i) want.push_back("alpha_" + std::to_string(i));
  for (int i = 1; i <= tubes; ++i) want.push_back("beta_" + std::to_string(i));
  for (int k = 1; k <= sensors; ++k)
    for (const char* c : {"x_", "y_", "z_"}) want.push_back(c + std::to_string(k));
  return want;
}
#endif

}  // namespace ctrforce
