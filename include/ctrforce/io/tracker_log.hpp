// ctrforce — the tracker log (CSV): header required, columns by name, every bad row an error with file:line.
#pragma once

#include <cmath>
#include <cstdlib>
#include <istream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/io/csv_columns.hpp"

namespace ctrforce {

/// One row of a tracker log (docs/reference/file-formats.md, Tracker log).
struct TrackerSample {
  double t = 0.0;
  Actuation q;
  Eigen::Matrix3Xd positions;  ///< (3, NS) measured sensor positions, base frame, m (NaN: dropout)
  /// (4, NS) sensor orientations qw, qx, qy, qz (sensor to base) where the log has the columns
  /// qw_k..qz_k (NaN for a sensor without them, or a dropout); empty if it has none.
  Eigen::Matrix4Xd orientations;
  long line = 0;  ///< 1-based line number in the log
};

/// Streaming reader of tracker logs: header required, columns by name, extra columns ignored.
/// Every malformed row is an InputError naming the file and line. With a `frame` (kept by
/// reference), rows come out in the model's conventions: base frame, m, encoder zeros added.
class TrackerLogReader {
 public:
  TrackerLogReader(std::istream& in, std::string source, const Robot& robot, int sensors,
                   const TrackerFrame* frame = nullptr);

  /// Whether the log has orientation (quaternion) columns for any sensor.
  bool has_orientations() const { return has_orientations_; }

  /// Next sample; false at the end of the log.
  bool next(TrackerSample& out);

  std::string where() const { return source_ + ":" + std::to_string(line_); }

 private:
  /// One numeric field; `may_drop`: an empty or nan field is a tracker dropout (NaN; the
  /// estimator predicts through the row), not an error.
  double field(const std::string& f, const std::string& name, bool may_drop) const;

  bool next_line(std::string& text);
  static std::vector<std::string> split(const std::string& text);

  std::istream& in_;
  std::string source_;
  const Robot& robot_;
  int sensors_ = 0, columns_ = 0;
  long line_ = 0;
  std::vector<int> want_index_;
  std::vector<std::string> want_name_;
  std::vector<int> quaternion_index_;  // per sensor: -1 (none) or the four columns qw, qx, qy, qz
  bool has_orientations_ = false;
  double previous_t_ = 0.0;
  bool have_previous_ = false;
  const TrackerFrame* frame_ = nullptr;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_LOG)
CTRFORCE_INLINE TrackerLogReader::TrackerLogReader(std::istream& in, std::string source, const Robot& robot,
                                                   int sensors, const TrackerFrame* frame)
    : in_(in), source_(std::move(source)), robot_(robot), sensors_(sensors), frame_(frame) {
  if (frame_) frame_->check_sizes(sensors, robot.tube_count(), source_);
  std::string header;
  if (!next_line(header)) throw InputError(source_ + ": empty log (a header row is required)");
  if (header.rfind("\xEF\xBB\xBF", 0) == 0) header.erase(0, 3);  // UTF-8 BOM (spreadsheet exports)
  const auto names = split(header);
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (index.count(names[i])) throw InputError(where() + ": duplicate column '" + names[i] + "'");
    index[names[i]] = static_cast<int>(i);
  }
  columns_ = static_cast<int>(names.size());
  const int n = robot.tube_count();
  const std::vector<std::string> want = tracker_log_columns(n, sensors);
  for (const auto& w : want) {
    auto it = index.find(w);
    if (it == index.end())
      throw InputError(where() + ": missing column '" + w + "' (need t, alpha_1..alpha_" + std::to_string(n) +
                       ", beta_1..beta_" + std::to_string(n) + " and x_k,y_k,z_k for " + std::to_string(sensors) +
                       " sensor(s))");
    want_index_.push_back(it->second);
    want_name_.push_back(w);
  }
  // A sensor the log has but the estimator was not told about would shift every location: an error.
  const std::string extra = "x_" + std::to_string(sensors + 1);
  if (index.count(extra))
    throw InputError(where() + ": column '" + extra + "' but " + std::to_string(sensors) +
                     " sensor location(s) given (--sensors, or the robot file's [[sensor]] entries): give one per "
                     "sensor of the log");
  // Optional orientations: all four quaternion columns of a sensor, or none.
  for (int k = 1; k <= sensors; ++k) {
    const std::string sfx = "_" + std::to_string(k);
    int present = 0;
    for (const char* c : {"qw", "qx", "qy", "qz"}) present += index.count(c + sfx) ? 1 : 0;
    if (present == 0) {
      quaternion_index_.push_back(-1);
      continue;
    }
    for (const char* c : {"qw", "qx", "qy", "qz"})
      if (!index.count(c + sfx))
        throw InputError(where() + ": missing column '" + c + sfx + "' (sensor " + std::to_string(k) +
                         " has some of qw" + sfx + ", qx" + sfx + ", qy" + sfx + ", qz" + sfx + ": give all four)");
    quaternion_index_.push_back(index["qw" + sfx]);
    for (const char* c : {"qx", "qy", "qz"}) quaternion_index_.push_back(index[c + sfx]);
    has_orientations_ = true;
  }
}

CTRFORCE_INLINE bool TrackerLogReader::next(TrackerSample& out) {
  std::string text;
  do {
    if (!next_line(text)) return false;
  } while (text.find_first_not_of(" \t\r") == std::string::npos);  // blank lines carry no row
  const auto fields = split(text);
  if (static_cast<int>(fields.size()) != columns_)
    throw InputError(where() + ": expected " + std::to_string(columns_) + " fields, got " +
                     std::to_string(fields.size()));
  std::vector<double> v(want_index_.size());
  const std::size_t first_position = 1 + 2 * static_cast<std::size_t>(robot_.tube_count());
  for (std::size_t j = 0; j < want_index_.size(); ++j)
    v[j] = field(fields[want_index_[j]], want_name_[j], j >= first_position);
  const int n = robot_.tube_count();
  out.t = v[0];
  if (have_previous_ && out.t < previous_t_)
    throw InputError(where() + ": time " + Robot::num(out.t) + " goes backwards (previous row " +
                     Robot::num(previous_t_) + ")");
  out.q = Actuation(Eigen::Map<const Eigen::VectorXd>(v.data() + 1, n),
                    Eigen::Map<const Eigen::VectorXd>(v.data() + 1 + n, n));
  if (frame_) out.q = frame_->actuation_to_model(out.q);
  out.q.validate(robot_, where());
  out.positions = Eigen::Map<const Eigen::Matrix3Xd>(v.data() + 1 + 2 * n, 3, sensors_);
  if (frame_) out.positions = frame_->positions_to_base(out.positions);
  if (has_orientations_) {
    out.orientations.setConstant(4, sensors_, std::numeric_limits<double>::quiet_NaN());
    std::size_t j = 0;
    for (int k = 0; k < sensors_; ++k) {
      if (quaternion_index_[j] < 0) {
        ++j;
        continue;
      }
      for (int c = 0; c < 4; ++c, ++j)
        out.orientations(c, k) = field(fields[static_cast<std::size_t>(quaternion_index_[j])],
                                       std::string(1, 'q') + "wxyz"[c] + "_" + std::to_string(k + 1), true);
    }
    if (frame_) out.orientations = frame_->orientations_to_base(out.orientations);
  } else {
    out.orientations.resize(4, 0);
  }
  out.line = line_;
  previous_t_ = out.t;
  have_previous_ = true;
  return true;
}

CTRFORCE_INLINE double TrackerLogReader::field(const std::string& f, const std::string& name, bool may_drop) const {
  if (may_drop && (f.empty() || f == "nan" || f == "NaN" || f == "NAN"))
    return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double x = f.empty() ? 0.0 : std::strtod(f.c_str(), &end);
  if (f.empty() || end != f.c_str() + f.size())
    throw InputError(where() + ": column '" + name + "': '" + f + "' is not a number");
  if (!std::isfinite(x)) throw InputError(where() + ": column '" + name + "' is not finite");
  return x;
}

CTRFORCE_INLINE bool TrackerLogReader::next_line(std::string& text) {
  if (!std::getline(in_, text)) return false;
  ++line_;
  if (!text.empty() && text.back() == '\r') text.pop_back();
  return true;
}

CTRFORCE_INLINE std::vector<std::string> TrackerLogReader::split(const std::string& text) {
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
#endif  // CTRFORCE_DEFINE_IO_TRACKER_LOG

}  // namespace ctrforce
