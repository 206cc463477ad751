// ctrforce — the tracker file (TOML): registration, position units, sensor offsets and
// actuator zeros of the tracker front end (core/tracker_frame.hpp). Written by `ctrforce calibrate
// --registration-out`, read by `--tracker`.
#pragma once

#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <string>

#include <Eigen/SVD>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/io/toml.hpp"

namespace ctrforce {

namespace detail {
CTRFORCE_INLINE Eigen::VectorXd toml_vector(const toml::node& node, const std::string& where, const std::string& key);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_TOML)
CTRFORCE_INLINE Eigen::VectorXd toml_vector(const toml::node& node, const std::string& where, const std::string& key) {
  const std::vector<double> v = toml_array(node, where, key);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
#endif
}  // namespace detail

/// Parse a tracker file (docs/reference/file-formats.md, Tracker file). Every key is optional: an empty file is the
/// identity front end (base frame, metres, points on the backbone).
CTRFORCE_INLINE TrackerFrame parse_tracker_toml(const std::string& text, const std::string& source);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_TOML)
CTRFORCE_INLINE TrackerFrame parse_tracker_toml(const std::string& text, const std::string& source) {
  const toml::table root = detail::parse_toml(text, source);
  TrackerFrame f;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k == "units") {
      if (!node.is_string()) throw InputError(source + ": key 'units' must be a string (\"m\" or \"mm\")");
      f.units = *node.value<std::string>();
      f.metres_per_unit = TrackerFrame::metres_per(f.units, source);
    } else if (k != "registration" && k != "sensor" && k != "actuation") {
      throw InputError(source + ": unknown key '" + k + "' (expected units, [registration], [[sensor]], [actuation])");
    }
  }
  if (const toml::node* r = root.get("registration")) {
    const toml::table* t = r->as_table();
    const std::string where = source + ": [registration]";
    if (!t) throw InputError(where + ": must be a table");
    for (const auto& [key, value] : *t) {
      const std::string k(key.str());
      if (k != "quaternion" && k != "translation" && k != "matrix")
        throw InputError(where + ": unknown key '" + k + "' (expected quaternion + translation, or matrix)");
    }
    if (t->get("matrix") && (t->get("quaternion") || t->get("translation")))
      throw InputError(where + ": give either matrix or quaternion + translation, not both");
    if (const toml::node* m = t->get("matrix")) {
      const toml::array* rows = m->as_array();
      if (!rows || rows->size() != 4) throw InputError(where + ": key 'matrix' must be 4 rows of 4 numbers");
      Eigen::Matrix4d T;
      for (int i = 0; i < 4; ++i) {
        const auto row = detail::toml_array((*rows)[static_cast<std::size_t>(i)], where, "matrix", 4);
        for (int j = 0; j < 4; ++j) T(i, j) = row[static_cast<std::size_t>(j)];
      }
      if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
        throw InputError(where + ": key 'matrix': the last row must be 0, 0, 0, 1");
      const Eigen::Matrix3d M = T.topLeftCorner<3, 3>();
      const double orth = (M.transpose() * M - Eigen::Matrix3d::Identity()).norm();
      if (orth > 1e-4 || M.determinant() < 0.0)
        throw InputError(where + ": key 'matrix': the upper left 3 x 3 is not a rotation (|R^T R - I| = " +
                         Robot::num(orth) + ", det = " + Robot::num(M.determinant()) + ")");
      // Rounded entries (a few digits): the nearest rotation.
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
      f.rotation = svd.matrixU() * svd.matrixV().transpose();
      f.translation = T.topRightCorner<3, 1>();
    } else {
      if (const toml::node* q = t->get("quaternion")) {
        const auto v = detail::toml_array(*q, where, "quaternion", 4);
        const double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
        if (std::abs(norm - 1.0) > 1e-4)
          throw InputError(where + ": key 'quaternion' (qw, qx, qy, qz) has norm " + Robot::num(norm) + ", expected 1");
        f.rotation = Eigen::Quaterniond(v[0] / norm, v[1] / norm, v[2] / norm, v[3] / norm).toRotationMatrix();
      }
      if (const toml::node* tr = t->get("translation")) f.translation = detail::toml_vec3(*tr, where, "translation");
    }
  }
  if (const toml::node* s = root.get("sensor")) {
    const toml::array* sensors = s->as_array();
    if (!sensors) throw InputError(source + ": 'sensor' must be an array of tables [[sensor]]");
    f.sensor_offsets_m.setZero(3, static_cast<Eigen::Index>(sensors->size()));
    int k = 0;
    for (const toml::node& n : *sensors) {
      const std::string where = source + ": sensor " + std::to_string(k + 1);
      const toml::table* t = n.as_table();
      if (!t) throw InputError(where + ": must be a table");
      for (const auto& [key, value] : *t)
        if (key.str() != "offset_m") throw InputError(where + ": unknown key '" + std::string(key.str()) + "'");
      if (const toml::node* o = t->get("offset_m"))
        f.sensor_offsets_m.col(k) = detail::toml_vec3(*o, where, "offset_m");
      ++k;
    }
  }
  if (const toml::node* a = root.get("actuation")) {
    const toml::table* t = a->as_table();
    const std::string where = source + ": [actuation]";
    if (!t) throw InputError(where + ": must be a table");
    for (const auto& [key, value] : *t) {
      const std::string k(key.str());
      if (k == "alpha_offset_rad")
        f.alpha_offset_rad = detail::toml_vector(value, where, k);
      else if (k == "beta_offset_m")
        f.beta_offset_m = detail::toml_vector(value, where, k);
      else
        throw InputError(where + ": unknown key '" + k + "' (expected alpha_offset_rad, beta_offset_m)");
    }
  }
  f.validate(source);
  return f;
}
#endif

CTRFORCE_INLINE TrackerFrame load_tracker(const std::string& path);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_TOML)
CTRFORCE_INLINE TrackerFrame load_tracker(const std::string& path) {
  return parse_tracker_toml(read_text_file(path), path);
}
#endif

/// The tracker file for `f`, round-trip exact (17 significant digits); `header` lines become
/// comments at the top.
CTRFORCE_INLINE std::string format_tracker_toml(const TrackerFrame& f, const std::string& header = "");
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_IO_TRACKER_TOML)
CTRFORCE_INLINE std::string format_tracker_toml(const TrackerFrame& f, const std::string& header) {
  std::ostringstream os = detail::toml_writer(header);
  auto list = [&](const auto& v) {
    os << '[';
    for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v(i);
    os << ']';
  };
  os << "units = \"" << f.units << "\"  # unit of the log's x_k, y_k, z_k\n\n";
  const Eigen::Quaterniond q(f.rotation);
  os << "[registration]  # p_base = metres_per_unit * (R p_log + translation)\n";
  os << "quaternion = ";
  list(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
  os << "  # R: qw, qx, qy, qz (base from tracker)\ntranslation = ";
  list(f.translation);
  os << "  # in the log's units\n";
  for (Eigen::Index k = 0; k < f.sensor_offsets_m.cols(); ++k) {
    os << "\n[[sensor]]  # sensor " << k + 1 << "\noffset_m = ";
    list(f.sensor_offsets_m.col(k));
    os << "  # innermost tube's material frame at the sensor\n";
  }
  if (f.alpha_offset_rad.size() || f.beta_offset_m.size()) {
    os << "\n[actuation]  # encoder zeros: model = log + offset\n";
    if (f.alpha_offset_rad.size()) {
      os << "alpha_offset_rad = ";
      list(f.alpha_offset_rad);
      os << '\n';
    }
    if (f.beta_offset_m.size()) {
      os << "beta_offset_m = ";
      list(f.beta_offset_m);
      os << '\n';
    }
  }
  return os.str();
}
#endif

}  // namespace ctrforce
