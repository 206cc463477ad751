// Bindings: the tracker log (io/tracker_log.hpp) as numpy arrays. Shapes are checked before
// anything is converted; the numbers are the C++ reader's and writer's.
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bindings.hpp"
#include "ctrforce/io/tracker_log.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

namespace {

/// A numpy (N, K, width) array to (N, K * width) rows; `k` < 0 takes the array's K.
Eigen::MatrixXd from_blocks(const Array& a, const char* name, long n, long k, long width, const char* what) {
  if (a.ndim() != 3 || a.shape(0) != n || a.shape(2) != width || (k >= 0 && a.shape(1) != k))
    throw InputError(std::string(name) + ": expected an array of shape (" + std::to_string(n) + ", " +
                     (k >= 0 ? std::to_string(k) : std::string("NS")) + ", " + std::to_string(width) + ") (" + what +
                     "), got " + shape_of(a));
  const long kk = static_cast<long>(a.shape(1));
  Eigen::MatrixXd out(n, kk * width);
  auto v = a.unchecked<3>();
  for (long i = 0; i < n; ++i)
    for (long j = 0; j < kk; ++j)
      for (long c = 0; c < width; ++c) out(i, j * width + c) = v(i, j, c);
  return out;
}

Eigen::MatrixXd from_rows(const Array& a, const char* name, long n, long cols, const std::string& what) {
  if (a.ndim() != 2 || a.shape(0) != n || (cols >= 0 && a.shape(1) != cols))
    throw InputError(std::string(name) + ": expected an array of shape (" + std::to_string(n) + ", " +
                     (cols >= 0 ? std::to_string(cols) : std::string("2n")) + ") (" + what + "), got " + shape_of(a));
  Eigen::MatrixXd out(n, a.shape(1));
  auto v = a.unchecked<2>();
  for (long i = 0; i < n; ++i)
    for (long j = 0; j < static_cast<long>(a.shape(1)); ++j) out(i, j) = v(i, j);
  return out;
}

TrackerLog make_log(const Array& t, const Array& q, const Array& positions, const std::optional<Array>& orientations,
                    const std::optional<Array>& loads, const py::dict& extra, const std::string& source) {
  if (t.ndim() != 1) throw InputError("t: expected an array of shape (N,), got " + shape_of(t));
  const long n = static_cast<long>(t.shape(0));
  TrackerLog log;
  log.source = source;
  log.t = Eigen::Map<const Eigen::VectorXd>(t.data(), n);
  log.q = from_rows(q, "q", n, -1, "alpha_1..alpha_n, beta_1..beta_n");
  log.positions = from_blocks(positions, "positions", n, -1, 3, "x, y, z per sensor");
  const long ns = log.sensors();
  log.orientations = orientations ? from_blocks(*orientations, "orientations", n, ns, 4, "qw, qx, qy, qz per sensor")
                                  : Eigen::MatrixXd(n, 0);
  log.loads = loads ? from_rows(*loads, "loads", n, 3, "load_fx, load_fy, load_fz") : Eigen::MatrixXd(n, 0);
  log.extra.resize(n, static_cast<Eigen::Index>(extra.size()));
  for (const auto& [key, value] : extra) {
    const std::string name = py::str(key);
    const Array a = Array::ensure(value);
    if (!a) {
      PyErr_Clear();
      throw InputError("extra['" + name + "']: not an array of numbers");
    }
    if (a.ndim() != 1 || a.shape(0) != n)
      throw InputError("extra['" + name + "']: expected an array of shape (" + std::to_string(n) + ",), got " +
                       shape_of(a));
    log.extra.col(static_cast<Eigen::Index>(log.extra_names.size())) = Eigen::Map<const Eigen::VectorXd>(a.data(), n);
    log.extra_names.push_back(name);
  }
  if (log.q.cols() % 2 != 0) throw InputError("q: expected 2n columns (alpha and beta per tube), got " + shape_of(q));
  log.validate();
  return log;
}

std::string to_csv(const TrackerLog& log, int digits) {
  std::ostringstream os;
  write_tracker_log(os, log, digits);
  return os.str();
}

TrackerLog parse(const std::string& text, const std::string& source, int tubes, int sensors) {
  std::istringstream in(text);
  return read_tracker_log(in, source, {tubes, sensors, true});
}

}  // namespace

void bind_io(py::module_& m) {
  py::class_<TrackerLog>(m, "TrackerLog",
                         "A tracker log as arrays, in the log's own frame, units and encoder zeros: the one reader "
                         "and writer of the CSV format (columns by name, dropouts as NaN, quaternions, known loads "
                         "load_f*, other columns kept in `extra`).")
      .def(py::init(&make_log), "t"_a, "q"_a, "positions"_a, "orientations"_a = py::none(), "loads"_a = py::none(),
           "extra"_a = py::dict(), "source"_a = "<memory>",
           "t (N,) s; q (N, 2n) alpha (rad) then beta (m); positions (N, NS, 3) (NaN: a dropout); orientations "
           "(N, NS, 4) qw, qx, qy, qz; loads (N, 3) known tip load, N; extra: further columns by name, (N,) each.")
      .def_static(
          "read",
          [](const std::string& path, int tubes, int sensors) {
            return load_tracker_log(path, {tubes, sensors, true});
          },
          "path"_a, "tubes"_a = 0, "sensors"_a = 0,
          "The log in the CSV file at path; tubes and sensors: what to expect (0: the header's). Errors "
          "(InputError) name the file and line.")
      .def_static("parse", &parse, "text"_a, "source"_a = "<text>", "tubes"_a = 0, "sensors"_a = 0,
                  "The log in CSV text; `source` names it in errors.")
      .def_readonly("source", &TrackerLog::source, "the file (or text) it was read from")
      .def_property_readonly("rows", &TrackerLog::rows, "N")
      .def("__len__", &TrackerLog::rows)
      .def_property_readonly("tubes", &TrackerLog::tubes, "n")
      .def_property_readonly("sensors", &TrackerLog::sensors, "NS")
      .def_readonly("t", &TrackerLog::t, "(N,) s")
      .def_readonly("q", &TrackerLog::q, "(N, 2n) alpha_1..alpha_n (rad), beta_1..beta_n (m), as logged")
      .def_property_readonly(
          "positions", [](const TrackerLog& l) { return row_blocks(l.positions, 3); },
          "(N, NS, 3) sensor positions in the log's frame and units; NaN: a dropout")
      .def_property_readonly(
          "orientations",
          [](const TrackerLog& l) -> py::object {
            if (l.orientations.cols() == 0) return py::none();
            return row_blocks(l.orientations, 4);
          },
          "(N, NS, 4) qw, qx, qy, qz sensor to tracker, or None (no quaternion columns)")
      .def_property_readonly(
          "loads",
          [](const TrackerLog& l) -> py::object {
            if (l.loads.cols() == 0) return py::none();
            return py::cast(l.loads);
          },
          "(N, 3) known tip load load_fx, load_fy, load_fz (N, base frame), or None")
      .def_property_readonly(
          "extra",
          [](const TrackerLog& l) {
            py::dict d;
            for (std::size_t k = 0; k < l.extra_names.size(); ++k)
              d[py::str(l.extra_names[k])] = Eigen::VectorXd(l.extra.col(static_cast<Eigen::Index>(k)));
            return d;
          },
          "the other columns by name, (N,) each (NaN where a field is not a number)")
      .def_property_readonly(
          "lines", [](const TrackerLog& l) { return l.lines; }, "1-based line of each row in the file (empty if made)")
      .def("to_csv", &to_csv, "digits"_a = 0,
           "The log as CSV text; digits 0: the shortest that read back to the same values.")
      .def(
          "write",
          [](const TrackerLog& l, const std::string& path, int digits) {
            std::ofstream out(path);
            if (!out) throw InputError(path + ": cannot open for writing");
            write_tracker_log(out, l, digits);
            out.flush();
            if (!out) throw InputError(path + ": write failed");
          },
          "path"_a, "digits"_a = 0, "Write the log as CSV to path (every write checked).")
      .def(py::pickle(
          [](const TrackerLog& l) {
            return py::make_tuple(l.source, l.t, l.q, l.positions, l.orientations, l.loads, l.extra_names, l.extra,
                                  l.lines);
          },
          [](const py::tuple& s) {
            TrackerLog l;
            l.source = s[0].cast<std::string>();
            l.t = s[1].cast<Eigen::VectorXd>();
            l.q = s[2].cast<Eigen::MatrixXd>();
            l.positions = s[3].cast<Eigen::MatrixXd>();
            l.orientations = s[4].cast<Eigen::MatrixXd>();
            l.loads = s[5].cast<Eigen::MatrixXd>();
            l.extra_names = s[6].cast<std::vector<std::string>>();
            l.extra = s[7].cast<Eigen::MatrixXd>();
            l.lines = s[8].cast<std::vector<long>>();
            l.validate();
            return l;
          }))
      .def("__repr__", [](const TrackerLog& l) {
        return "TrackerLog(" + l.source + ": " + std::to_string(l.rows()) + " rows, " + std::to_string(l.tubes()) +
               " tubes, " + std::to_string(l.sensors()) + " sensors)";
      });
}

}  // namespace ctrforce::python
