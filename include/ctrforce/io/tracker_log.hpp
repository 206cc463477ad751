// ctrforce — the tracker log (CSV): header required, columns by name, every bad row an error with
// file:line. Read row by row (TrackerLogReader, the estimator's stream) or whole into arrays
// (TrackerLog: calibration, replay, the viewer, Python), and written back (write_tracker_log).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/core/tracker_sample.hpp"
#include "ctrforce/io/csv_columns.hpp"
#include "ctrforce/io/toml.hpp"

namespace ctrforce {

/// What a reader expects of a log without a robot: tubes and sensors (0: as many as the header
/// has, alpha_k and beta_k, x_k, y_k and z_k), and whether the other columns are kept.
struct TrackerLogLayout {
  int tubes = 0;
  int sensors = 0;
  bool keep_extra = false;
};

/// Streaming reader of tracker logs: header required, columns by name, extra columns ignored.
/// Every malformed row is an InputError naming the file and line. With a `frame` (kept by
/// reference), rows come out in the model's conventions: base frame, m, encoder zeros added.
class TrackerLogReader {
 public:
  TrackerLogReader(std::istream& in, std::string source, const Robot& robot, int sensors,
                   const TrackerFrame* frame = nullptr);
  /// The log as written (no frame, actuation not checked against a robot): calibration, replay.
  TrackerLogReader(std::istream& in, std::string source, TrackerLogLayout layout);

  int tubes() const { return tubes_; }
  int sensors() const { return sensors_; }
  bool has_loads() const { return !load_index_.empty(); }
  /// The columns a log has beyond the tracker log's (kept with TrackerLogLayout::keep_extra).
  const std::vector<std::string>& extra_names() const { return extra_names_; }

  /// Whether the log has orientation (quaternion) columns for any sensor.
  bool has_orientations() const { return has_orientations_; }

  /// Next sample; false at the end of the log.
  bool next(TrackerSample& out);

  std::string where() const { return source_ + ":" + std::to_string(line_); }

 private:
  void read_header(bool keep_extra);
  /// One numeric field; `may_drop`: an empty or nan field is a tracker dropout (NaN; the
  /// estimator predicts through the row), not an error.
  double field(const std::string& f, const std::string& name, bool may_drop) const;

  bool next_line(std::string& text);
  static std::vector<std::string> split(const std::string& text);

  std::istream& in_;
  std::string source_;
  const Robot* robot_ = nullptr;  // checks each row's actuation (null: the log as written)
  int tubes_ = 0, sensors_ = 0, columns_ = 0;
  long line_ = 0;
  std::vector<int> want_index_;
  std::vector<std::string> want_name_;
  std::vector<int> quaternion_index_;  // per sensor: -1 (none) or the four columns qw, qx, qy, qz
  std::vector<int> load_index_;        // load_fx, load_fy, load_fz, or none
  std::vector<int> extra_index_;
  std::vector<std::string> extra_names_;
  bool has_orientations_ = false;
  double previous_t_ = 0.0;
  bool have_previous_ = false;
  const TrackerFrame* frame_ = nullptr;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_LOG)
CTRFORCE_INLINE TrackerLogReader::TrackerLogReader(std::istream& in, std::string source, const Robot& robot,
                                                   int sensors, const TrackerFrame* frame)
    : in_(in),
      source_(std::move(source)),
      robot_(&robot),
      tubes_(robot.tube_count()),
      sensors_(sensors),
      frame_(frame) {
  if (frame_) frame_->check_sizes(sensors, robot.tube_count(), source_);
  read_header(false);
}

CTRFORCE_INLINE TrackerLogReader::TrackerLogReader(std::istream& in, std::string source, TrackerLogLayout layout)
    : in_(in), source_(std::move(source)), tubes_(layout.tubes), sensors_(layout.sensors) {
  read_header(layout.keep_extra);
}

CTRFORCE_INLINE void TrackerLogReader::read_header(bool keep_extra) {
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
  const auto has = [&](const std::string& c, int k) { return index.count(c + std::to_string(k)) > 0; };
  if (tubes_ == 0)
    while (has("alpha_", tubes_ + 1) && has("beta_", tubes_ + 1)) ++tubes_;
  const bool count_sensors = sensors_ == 0;
  if (count_sensors)
    while (has("x_", sensors_ + 1) && has("y_", sensors_ + 1) && has("z_", sensors_ + 1)) ++sensors_;
  if (tubes_ == 0 || sensors_ == 0)
    throw InputError(where() + ": need columns t, alpha_k and beta_k per tube, x_k, y_k and z_k per sensor");
  const int n = tubes_;
  const int sensors = sensors_;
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
  if (!count_sensors && index.count(extra))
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
  // Optional known loads: all three components or none.
  int loads = 0;
  for (const char* c : {"load_fx", "load_fy", "load_fz"}) loads += index.count(c) ? 1 : 0;
  if (loads != 0 && loads != 3) throw InputError(where() + ": known loads need all of load_fx, load_fy, load_fz");
  if (loads == 3)
    for (const char* c : {"load_fx", "load_fy", "load_fz"}) load_index_.push_back(index[c]);
  if (keep_extra) {
    std::vector<bool> used(names.size(), false);
    for (int i : want_index_) used[static_cast<std::size_t>(i)] = true;
    for (int i : quaternion_index_)
      if (i >= 0) used[static_cast<std::size_t>(i)] = true;
    for (int i : load_index_) used[static_cast<std::size_t>(i)] = true;
    for (std::size_t i = 0; i < names.size(); ++i)
      if (!used[i]) {
        extra_index_.push_back(static_cast<int>(i));
        extra_names_.push_back(names[i]);
      }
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
  const std::size_t first_position = 1 + 2 * static_cast<std::size_t>(tubes_);
  for (std::size_t j = 0; j < want_index_.size(); ++j)
    v[j] = field(fields[want_index_[j]], want_name_[j], j >= first_position);
  const int n = tubes_;
  out.t = v[0];
  if (have_previous_ && out.t < previous_t_)
    throw InputError(where() + ": time " + Robot::num(out.t) + " goes backwards (previous row " +
                     Robot::num(previous_t_) + ")");
  out.q = Actuation(Eigen::Map<const Eigen::VectorXd>(v.data() + 1, n),
                    Eigen::Map<const Eigen::VectorXd>(v.data() + 1 + n, n));
  if (frame_) out.q = frame_->actuation_to_model(out.q);
  if (robot_) out.q.validate(*robot_, where());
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
  out.load.resize(static_cast<Eigen::Index>(load_index_.size()));
  for (std::size_t c = 0; c < load_index_.size(); ++c)
    out.load(static_cast<Eigen::Index>(c)) =
        field(fields[static_cast<std::size_t>(load_index_[c])], std::string("load_f") + "xyz"[c], false);
  out.extra.resize(static_cast<Eigen::Index>(extra_index_.size()));
  for (std::size_t c = 0; c < extra_index_.size(); ++c) {
    const std::string& f = fields[static_cast<std::size_t>(extra_index_[c])];
    char* end = nullptr;
    const double x = f.empty() ? 0.0 : std::strtod(f.c_str(), &end);
    out.extra(static_cast<Eigen::Index>(c)) =
        !f.empty() && end == f.c_str() + f.size() ? x : std::numeric_limits<double>::quiet_NaN();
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

/// A whole tracker log in memory, as arrays, in the log's own frame, units and encoder zeros
/// (the columns of docs/reference/file-formats.md, in the order they are written). N rows.
struct TrackerLog {
  std::string source;                    ///< the file (or "<text>") in error messages
  Eigen::VectorXd t;                     ///< (N) s, non-decreasing
  Eigen::MatrixXd q;                     ///< (N, 2n) alpha_1..alpha_n (rad), beta_1..beta_n (m)
  Eigen::MatrixXd positions;             ///< (N, 3 NS) x_1, y_1, z_1, x_2, ..; NaN: a dropout
  Eigen::MatrixXd orientations;          ///< (N, 4 NS) qw_1, qx_1, qy_1, qz_1, ..; (N, 0): none
  Eigen::MatrixXd loads;                 ///< (N, 3) load_fx, load_fy, load_fz (N); (N, 0): none
  std::vector<std::string> extra_names;  ///< further columns, written after the others
  Eigen::MatrixXd extra;                 ///< (N, extra_names.size())
  std::vector<long> lines;               ///< 1-based line of each row in `source`; empty if made in memory

  long rows() const { return static_cast<long>(t.size()); }
  int tubes() const { return static_cast<int>(q.cols() / 2); }
  int sensors() const { return static_cast<int>(positions.cols() / 3); }
  /// Throws InputError naming `source` when the arrays do not fit together or a value is not
  /// allowed (time backwards, a non-finite actuation or load, an infinite position).
  void validate() const;
};

/// The rows of a TrackerLog as a stream of samples (run_estimator's SampleSource), in the
/// model's conventions through `frame` (kept by reference; null: the log is in the base frame,
/// in m). The log is validated first; kept by reference.
class TrackerLogRows {
 public:
  explicit TrackerLogRows(const TrackerLog& log, const TrackerFrame* frame = nullptr);
  bool operator()(TrackerSample& out);

 private:
  const TrackerLog* log_;
  const TrackerFrame* frame_;
  Eigen::Index next_ = 0;
};

/// Every row of the log in `in` (header first), as written: columns by name, the tubes and
/// sensors of `layout` (0: the header's), errors naming `source` and the line.
CTRFORCE_INLINE TrackerLog read_tracker_log(std::istream& in, const std::string& source, TrackerLogLayout layout = {});
/// The log in the file at `path`.
CTRFORCE_INLINE TrackerLog load_tracker_log(const std::string& path, TrackerLogLayout layout = {});
/// The log as CSV: `digits` significant digits, 0 the shortest that read back to the same values.
CTRFORCE_INLINE void write_tracker_log(std::ostream& os, const TrackerLog& log, int digits = 0);

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_LOG)
CTRFORCE_INLINE void TrackerLog::validate() const {
  const auto n = t.size();
  const auto fail = [&](const std::string& why) { throw InputError(source + ": " + why); };
  const auto rows_of = [&](const Eigen::MatrixXd& m, const char* name, Eigen::Index cols_multiple) {
    if (m.rows() != n || (cols_multiple > 0 && m.cols() % cols_multiple != 0))
      fail(std::string(name) + " has " + std::to_string(m.rows()) + " rows and " + std::to_string(m.cols()) +
           " columns for " + std::to_string(n) + " samples");
  };
  rows_of(q, "q", 2);
  rows_of(positions, "positions", 3);
  if (q.cols() == 0 || positions.cols() == 0) fail("a log needs at least one tube and one sensor");
  if (orientations.size() > 0) rows_of(orientations, "orientations", 4);
  if (orientations.size() > 0 && orientations.cols() / 4 != positions.cols() / 3)
    fail("orientations for " + std::to_string(orientations.cols() / 4) + " sensors, positions for " +
         std::to_string(sensors()));
  if (loads.size() > 0 && (loads.rows() != n || loads.cols() != 3))
    fail("loads: expected " + std::to_string(n) + " rows of (fx, fy, fz), got " + std::to_string(loads.rows()) + " x " +
         std::to_string(loads.cols()));
  if (extra.cols() != static_cast<Eigen::Index>(extra_names.size()) || (extra.cols() > 0 && extra.rows() != n))
    fail(std::to_string(extra_names.size()) + " extra column names for an array of " + std::to_string(extra.rows()) +
         " x " + std::to_string(extra.cols()));
  if (!lines.empty() && static_cast<Eigen::Index>(lines.size()) != n) fail("lines has the wrong length");
  std::vector<std::string> names = tracker_log_columns(tubes(), sensors());
  for (const std::string& name : extra_names) {
    if (name.empty() || name.find_first_of(",\r\n\"") != std::string::npos)
      fail("extra column '" + name + "': a column name must be non-empty, without commas, quotes or line breaks");
    const bool quaternion = name.size() > 3 && name[0] == 'q' && std::strchr("wxyz", name[1]) && name[2] == '_';
    if (quaternion || name.rfind("load_f", 0) == 0 || std::find(names.begin(), names.end(), name) != names.end())
      fail("extra column '" + name + "': the name of a column the log has or may have");
    names.push_back(name);
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::string row = "row " + std::to_string(i + 1);
    if (!std::isfinite(t(i))) fail(row + ": t is not finite");
    if (i > 0 && t(i) < t(i - 1)) fail(row + ": time " + Robot::num(t(i)) + " goes backwards");
    if (!q.row(i).allFinite()) fail(row + ": an actuation is not finite");
    if (positions.row(i).array().isInf().any()) fail(row + ": a position is infinite");
    if (loads.size() > 0 && !loads.row(i).allFinite()) fail(row + ": a load is not finite");
  }
}

CTRFORCE_INLINE TrackerLogRows::TrackerLogRows(const TrackerLog& log, const TrackerFrame* frame)
    : log_(&log), frame_(frame) {
  log.validate();
}

CTRFORCE_INLINE bool TrackerLogRows::operator()(TrackerSample& out) {
  const TrackerLog& g = *log_;
  if (next_ >= g.rows()) return false;
  const Eigen::Index i = next_++;
  const int ns = g.sensors();
  out.t = g.t(i);
  out.q = Actuation::from_q(g.q.row(i).transpose());
  const Eigen::RowVectorXd p = g.positions.row(i);  // x_1, y_1, z_1, x_2, ..: the columns of (3, NS)
  out.positions = Eigen::Map<const Eigen::Matrix3Xd>(p.data(), 3, ns);
  out.orientations.resize(4, g.orientations.cols() > 0 ? ns : 0);
  if (g.orientations.cols() > 0) {
    const Eigen::RowVectorXd o = g.orientations.row(i);
    out.orientations = Eigen::Map<const Eigen::Matrix4Xd>(o.data(), 4, ns);
  }
  if (frame_) {
    out.q = frame_->actuation_to_model(out.q);
    out.positions = frame_->positions_to_base(out.positions);
    if (out.orientations.cols() > 0) out.orientations = frame_->orientations_to_base(out.orientations);
  }
  out.load = g.loads.cols() > 0 ? Eigen::VectorXd(g.loads.row(i).transpose()) : Eigen::VectorXd();
  out.extra = g.extra.cols() > 0 ? Eigen::VectorXd(g.extra.row(i).transpose()) : Eigen::VectorXd();
  out.line = g.lines.empty() ? 0 : g.lines[static_cast<std::size_t>(i)];
  return true;
}

CTRFORCE_INLINE TrackerLog read_tracker_log(std::istream& in, const std::string& source, TrackerLogLayout layout) {
  TrackerLogReader reader(in, source, layout);
  std::vector<TrackerSample> rows;
  TrackerSample s;
  while (reader.next(s)) rows.push_back(s);  // none: an empty log, the caller says what it needs
  const auto n = static_cast<Eigen::Index>(rows.size());
  const int tubes = reader.tubes(), sensors = reader.sensors();
  TrackerLog log;
  log.source = source;
  log.t.resize(n);
  log.q.resize(n, 2 * tubes);
  log.positions.resize(n, 3 * sensors);
  log.orientations.resize(n, reader.has_orientations() ? 4 * sensors : 0);
  log.loads.resize(n, reader.has_loads() ? 3 : 0);
  log.extra_names = reader.extra_names();
  log.extra.resize(n, static_cast<Eigen::Index>(log.extra_names.size()));
  for (Eigen::Index i = 0; i < n; ++i) {
    const TrackerSample& r = rows[static_cast<std::size_t>(i)];
    log.t(i) = r.t;
    log.q.row(i) << r.q.alpha.transpose(), r.q.beta.transpose();
    log.positions.row(i) = Eigen::Map<const Eigen::RowVectorXd>(r.positions.data(), 3 * sensors);
    if (log.orientations.cols() > 0)
      log.orientations.row(i) = Eigen::Map<const Eigen::RowVectorXd>(r.orientations.data(), 4 * sensors);
    if (log.loads.cols() > 0) log.loads.row(i) = r.load.transpose();
    if (log.extra.cols() > 0) log.extra.row(i) = r.extra.transpose();
    log.lines.push_back(r.line);
  }
  return log;
}

CTRFORCE_INLINE TrackerLog load_tracker_log(const std::string& path, TrackerLogLayout layout) {
  check_input_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file (" + std::strerror(errno) + ")");
  return read_tracker_log(in, path, layout);
}

CTRFORCE_INLINE void write_tracker_log(std::ostream& os, const TrackerLog& log, int digits) {
  log.validate();
  CsvColumns<Eigen::Index> c;
  const auto col = [&](const Eigen::MatrixXd& m, Eigen::Index j) {
    return [&m, j](const Eigen::Index& i) { return m(i, j); };
  };
  c.add("t", [&log](const Eigen::Index& i) { return log.t(i); });
  const int n = log.tubes(), ns = log.sensors();
  for (int k = 0; k < 2 * n; ++k) c.add((k < n ? "alpha_" : "beta_") + std::to_string(k % n + 1), col(log.q, k));
  for (int k = 0; k < 3 * ns; ++k)
    c.add(std::string(1, "xyz"[k % 3]) + "_" + std::to_string(k / 3 + 1), col(log.positions, k));
  for (int k = 0; k < log.orientations.cols(); ++k)
    c.add(std::string("q") + "wxyz"[k % 4] + "_" + std::to_string(k / 4 + 1), col(log.orientations, k));
  for (int k = 0; k < log.loads.cols(); ++k) c.add(std::string("load_f") + "xyz"[k], col(log.loads, k));
  for (std::size_t k = 0; k < log.extra_names.size(); ++k)
    c.add(log.extra_names[k], col(log.extra, static_cast<Eigen::Index>(k)));
  c.write_header(os);
  for (Eigen::Index i = 0; i < log.t.size(); ++i) c.write_row(os, i, digits);
}
#endif

}  // namespace ctrforce
