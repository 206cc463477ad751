// The streaming Estimator and the estimates CSV (bind_observer.cpp: its options, modes and estimates).
#include <optional>
#include <sstream>
#include <tuple>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bind_options.hpp"
#include "bindings.hpp"
#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_estimator(py::module_& m) {
  py::class_<Estimator>(m, "Estimator",
                        "Streaming force and shape estimator (one per thread); the method is options.method.")
      .def(py::init([](Robot robot, std::vector<double> forces, std::vector<double> sensors, ObserverOptions o,
                       PcsOptions p, const std::optional<Array>& offsets) {
             const long ns = static_cast<long>(sensors.size());
             Eigen::Matrix3Xd off = offsets ? points_from_rows(*offsets, "sensor_offsets", ns) : Eigen::Matrix3Xd();
             return Estimator(std::move(robot), std::move(forces), std::move(sensors), o, p, std::move(off));
           }),
           "robot"_a, "force_fractions"_a, "sensor_fractions"_a, "options"_a = ObserverOptions{},
           "pcs_options"_a = PcsOptions{}, "sensor_offsets"_a = py::none(),
           "sensor_offsets: (NS, 3) tracked points off the backbone, innermost tube's material frame, m "
           "(TrackerFrame.sensor_offsets_m); None: on the backbone.")
      .def(
          "update",
          [](Estimator& e, double t, const Actuation& q, const Array& measured,
             const std::optional<Array>& orientations) {
            const long ns = e.model().sensor_count();
            const Eigen::Matrix3Xd m = points_from_rows(measured, "measured", ns, true);
            const Eigen::Matrix4Xd o =
                orientations ? quaternions_from_rows(*orientations, "orientations", ns) : Eigen::Matrix4Xd();
            py::gil_scoped_release release;
            return e.update(t, q, m, o);
          },
          "t"_a, "actuation"_a, "measured"_a, "orientations"_a = py::none(),
          "One sample: measured is (NS, 3) in the base frame (m); NaN rows are dropouts (predicted through). "
          "orientations (optional, NS, 4): quaternions qw, qx, qy, qz (sensor to base; the coil axis is the "
          "sensor's z), NaN rows for sensors without one; the iekf weighs the coil axes with "
          "options.orientation_noise.")
      .def(
          "run",
          [](Estimator& e, const Eigen::VectorXd& t, const Eigen::MatrixXd& q, const Eigen::MatrixXd& measured,
             const std::optional<Eigen::MatrixXd>& orientations) {
            const Eigen::Index N = t.size(), nf = e.model().force_count(), ns = e.model().sensor_count();
            if (q.rows() != N || measured.rows() != N || measured.cols() != 3 * ns)
              throw InputError("Estimator.run: expected t (N,), q (N, 2n) and measured (N, 3*NS) with NS = " +
                               std::to_string(ns));
            if (orientations && (orientations->rows() != N || orientations->cols() != 4 * ns))
              throw InputError("Estimator.run: expected orientations (N, 4*NS) with NS = " + std::to_string(ns) +
                               ", got (" + std::to_string(orientations->rows()) + ", " +
                               std::to_string(orientations->cols()) + ")");
            if (orientations && (orientations->array().isInf()).any())
              throw InputError("Estimator.run: non-finite orientation (NaN marks a missing one; inf is an error)");
            if ((measured.array().isInf()).any() || !t.allFinite() || !q.allFinite())
              throw InputError("Estimator.run: non-finite value (NaN positions are dropouts; inf is an error)");
            Eigen::MatrixXd forces(N, 3 * nf), tips(N, 3), force_std = Eigen::MatrixXd::Zero(N, 3 * nf);
            Eigen::VectorXd residual(N);
            std::vector<std::string> status(static_cast<std::size_t>(N));
            {
              py::gil_scoped_release release;
              for (Eigen::Index k = 0; k < N; ++k) {
                const Eigen::VectorXd row = measured.row(k).transpose();
                Eigen::Matrix4Xd quat(4, orientations ? ns : 0);
                if (orientations) {
                  const Eigen::VectorXd qrow = orientations->row(k).transpose();
                  quat = Eigen::Map<const Eigen::Matrix4Xd>(qrow.data(), 4, ns);
                }
                const Estimate est = e.update(t(k), Actuation::from_q(q.row(k).transpose()),
                                              Eigen::Map<const Eigen::Matrix3Xd>(row.data(), 3, ns), quat);
                forces.row(k) = Eigen::Map<const Eigen::RowVectorXd>(est.forces.data(), 3 * nf);
                tips.row(k) = est.tip.transpose();
                residual(k) = est.residual;
                status[static_cast<std::size_t>(k)] = status_name(est.status);
                const Eigen::Matrix3Xd sd = est.force_std();
                force_std.row(k) = Eigen::Map<const Eigen::RowVectorXd>(sd.data(), 3 * nf);
              }
            }
            py::dict out;
            out["forces"] = forces;
            out["tip"] = tips;
            out["residual"] = residual;
            out["force_std"] = force_std;
            out["status"] = status;
            return out;
          },
          "t"_a, "q"_a, "measured"_a, "orientations"_a = py::none(),
          "All samples in C++: t (N,), q (N, 2n), measured (N, 3*NS) as x_1,y_1,z_1,x_2,..., optionally "
          "orientations (N, 4*NS) as qw_1,qx_1,qy_1,qz_1,qw_2,...; returns a dict "
          "with forces (N, 3*NF), force_std (N, 3*NF; zeros for kpcs), tip (N, 3), residual (N,) and status (N "
          "strings).")
      .def("shape", &Estimator::shape, "Dense estimated backbone at the last sample.")
      .def("reset", &Estimator::reset, "Forget every sample: the next update starts a new run.")
      .def_property_readonly("mode", &Estimator::mode, "the current kpcs ObserverMode (kpcs only)")
      .def_property_readonly("samples", &Estimator::samples, "samples processed since the start or reset")
      .def("__repr__", [](const Estimator& e) {
        return "Estimator(forces=" + std::to_string(e.model().force_count()) +
               ", sensors=" + std::to_string(e.model().sensor_count()) + ", samples=" + std::to_string(e.samples()) +
               ")";
      });

  // The checks behind `ctrforce estimate`'s implausible-measurement warnings, for ctrforce live.
  py::class_<PlausibilityCheck>(m, "PlausibilityCheck",
                                "Warnings for implausible tracker measurements: a sensor far from the estimated robot "
                                "or one that jumped between samples (the wrong frame, units or sensor order, a coil "
                                "out of its field), as ctrforce estimate prints them.")
      .def(py::init([](double max_distance, double max_jump) {
             if (!(max_distance >= 0) || !(max_jump >= 0))
               throw InputError("PlausibilityCheck: max_distance and max_jump must be >= 0 (0: off)");
             return PlausibilityCheck(PlausibilityOptions{max_distance, max_jump});
           }),
           "max_distance"_a = PlausibilityOptions{}.max_distance, "max_jump"_a = PlausibilityOptions{}.max_jump,
           "max_distance: measured to estimated sensor, max_jump: a sensor's motion between two samples, both in "
           "robot lengths (beta_1); 0 turns a check off.")
      .def(
          "check",
          [](PlausibilityCheck& c, const Array& measured, const Array& estimated, double robot_length) {
            const Eigen::Matrix3Xd m = points_from_rows(measured, "measured", -1, true);
            const Eigen::Matrix3Xd e = points_from_rows(estimated, "estimated", m.cols());
            if (!(robot_length > 0)) throw InputError("PlausibilityCheck.check: robot_length must be > 0");
            return c.check(m, e, robot_length);
          },
          "measured"_a, "estimated"_a, "robot_length"_a,
          "One message per implausible sensor at this sample (empty: none). measured (NS, 3) m, NaN rows are "
          "dropouts; estimated (NS, 3) m (Estimate.sensors); robot_length: beta_1, m. Remembers the last "
          "measurement of each sensor for the jump check.");

  // The estimates CSV as `ctrforce estimate` writes it, for writers in Python (ctrforce live).
  m.def(
      "estimate_csv_header",
      [](int forces, bool uncertainty, int sensors) {
        if (forces < 1) throw InputError("estimate_csv_header: need at least one force");
        if (sensors < 0) throw InputError("estimate_csv_header: sensors must be >= 0");
        std::ostringstream os;
        write_estimates_header(os, forces, uncertainty, sensors);
        return os.str();
      },
      "force_count"_a, "uncertainty"_a, "sensors"_a = 0,
      "The header line (with newline) of the estimates CSV; uncertainty: the sf* and iekf columns, with the "
      "noise_k column of each of `sensors` sensors.");
  m.def(
      "estimate_csv_row",
      [](const Estimate& e) {
        std::ostringstream os;
        write_estimate_row(os, e);
        return os.str();
      },
      "estimate"_a, "One estimates CSV line (with newline), the columns and precision of ctrforce estimate.");
  m.def(
      "parse_observer_toml",
      [](const std::string& text, const std::string& source) {
        ObserverOptions obs;
        PcsOptions pcs;
        parse_observer_toml(text, source, obs, pcs);
        return std::make_tuple(obs, pcs);
      },
      "text"_a, "source"_a = "<string>",
      "(ObserverOptions, PcsOptions) from an estimator TOML (ctrforce estimate --config); errors name source and key.");
}

}  // namespace ctrforce::python
