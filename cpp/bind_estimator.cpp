// The streaming Estimator, its run over a log, its session and the estimates CSV (bind_observer.cpp: its options, modes
// and estimates).
#include <algorithm>
#include <memory>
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
#include "ctrforce/core/tracker_frame.hpp"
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
      .def_static(
          "patch_load",
          [](Robot robot, std::vector<double> sensors, ObserverOptions o, PcsOptions p,
             const std::optional<Array>& offsets) {
            const long ns = static_cast<long>(sensors.size());
            Eigen::Matrix3Xd off = offsets ? points_from_rows(*offsets, "sensor_offsets", ns) : Eigen::Matrix3Xd();
            return Estimator::patch_load(std::move(robot), std::move(sensors), o, p, std::move(off));
          },
          "robot"_a, "sensor_fractions"_a, "options"_a = ObserverOptions{}, "pcs_options"_a = PcsOptions{},
          "sensor_offsets"_a = py::none(),
          "An estimator of a line load as one uniform patch at an unknown place (ctrforce estimate --forces "
          "patch; the iekf): Estimate.forces is its resultant, Estimate.line its centroid and extent (line.node_s "
          "the patch's ends).")
      .def_static(
          "line_load",
          [](Robot robot, int functions, std::vector<double> sensors, ObserverOptions o, PcsOptions p,
             const std::optional<Array>& offsets) {
            const long ns = static_cast<long>(sensors.size());
            Eigen::Matrix3Xd off = offsets ? points_from_rows(*offsets, "sensor_offsets", ns) : Eigen::Matrix3Xd();
            return Estimator::line_load(std::move(robot), functions, std::move(sensors), o, p, std::move(off));
          },
          "robot"_a, "functions"_a, "sensor_fractions"_a, "options"_a = ObserverOptions{},
          "pcs_options"_a = PcsOptions{}, "sensor_offsets"_a = py::none(),
          "An estimator of a distributed load in `functions` (1..16) hats over the robot (ctrforce estimate "
          "--forces line:K): Estimate.forces are the basis coefficients (each the resultant of its function), "
          "Estimate.line the resultant, centroid and profile.")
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
          [](Estimator& e, const TrackerLog& log, const std::optional<TrackerFrame>& tracker, long shapes,
             double warn_distance, double warn_jump) {
            if (!(warn_distance >= 0) || !(warn_jump >= 0))
              throw InputError("Estimator.run: warn_distance and warn_jump must be >= 0 (0: off)");
            if (tracker)
              tracker->check_sizes(static_cast<int>(e.model().sensor_count()), e.model().robot().tube_count(),
                                   "Estimator.run: tracker");
            RunOptions o;
            o.source = log.source;
            o.plausibility = {warn_distance, warn_jump};
            o.shapes_from = shapes == 0 ? -1 : shapes < 0 ? 0 : std::max(0L, log.rows() - shapes);
            const TrackerLogRows rows(log, tracker ? &*tracker : nullptr);  // validates the log
            py::gil_scoped_release release;
            return run_estimator(e, rows, o);
          },
          "log"_a, "tracker"_a = py::none(), "shapes"_a = 0, "warn_distance"_a = PlausibilityOptions{}.max_distance,
          "warn_jump"_a = PlausibilityOptions{}.max_jump,
          "Every row of a TrackerLog in C++ (the driver behind ctrforce estimate): a Trajectory. The log is in "
          "the base frame and in m unless `tracker` (TrackerFrame) says otherwise; shapes: keep the estimated "
          "backbones of the last `shapes` samples (-1: all, 0: none); warn_distance / warn_jump: the "
          "implausible-measurement checks (robot lengths; 0: off), reported in Trajectory.warnings. Goes on "
          "from the estimator's state (reset() for a new run). Errors name the log and line.")
      .def("shape", &Estimator::shape, "Dense estimated backbone at the last sample.")
      .def("reset", &Estimator::reset, "Forget every sample: the next update starts a new run.")
      .def_property_readonly("mode", &Estimator::mode, "the current kpcs ObserverMode (kpcs only)")
      .def_property_readonly("samples", &Estimator::samples, "samples processed since the start or reset")
      .def("__repr__", [](const Estimator& e) {
        return "Estimator(forces=" + std::to_string(e.model().force_count()) +
               ", sensors=" + std::to_string(e.model().sensor_count()) + ", samples=" + std::to_string(e.samples()) +
               ")";
      });

  // The stepping behind Estimator.run, for a per-sample loop (ctrforce live).
  py::class_<EstimatorSession>(m, "EstimatorSession",
                               "An Estimator stepped sample by sample with ctrforce estimate's checks: the "
                               "implausible-measurement warnings (a sensor far from the estimated robot, or one that "
                               "jumped: the wrong frame, units or sensor order, a coil out of its field) and errors "
                               "that name the source.")
      .def(py::init([](Estimator& e, std::string source, double warn_distance, double warn_jump) {
             if (!(warn_distance >= 0) || !(warn_jump >= 0))
               throw InputError("EstimatorSession: warn_distance and warn_jump must be >= 0 (0: off)");
             return std::make_unique<EstimatorSession>(e, std::move(source),
                                                       PlausibilityOptions{warn_distance, warn_jump});
           }),
           py::keep_alive<1, 2>(), "estimator"_a, "source"_a = "<samples>",
           "warn_distance"_a = PlausibilityOptions{}.max_distance, "warn_jump"_a = PlausibilityOptions{}.max_jump,
           "warn_distance: measured to estimated sensor, warn_jump: a sensor's motion between two samples, both in "
           "robot lengths (beta_1); 0 turns a check off.")
      .def(
          "step",
          [](EstimatorSession& s, double t, const Actuation& q, const Array& measured,
             const std::optional<Array>& orientations, long line) {
            const long ns = s.estimator().model().sensor_count();
            TrackerSample sample;
            sample.t = t;
            sample.q = q;
            sample.positions = points_from_rows(measured, "measured", ns, true);
            if (orientations) sample.orientations = quaternions_from_rows(*orientations, "orientations", ns);
            sample.line = line;
            py::gil_scoped_release release;
            return s.step(sample);
          },
          "t"_a, "actuation"_a, "measured"_a, "orientations"_a = py::none(), "line"_a = 0,
          "One sample, as Estimator.update takes it (base frame, m); then `warnings` holds its warnings. line: "
          "where it came from, for the messages (0: none).")
      .def_property_readonly("warnings", &EstimatorSession::warnings, "SampleWarning list of the last step")
      .def_property_readonly(
          "estimator", [](EstimatorSession& s) -> Estimator& { return s.estimator(); },
          py::return_value_policy::reference_internal, "the Estimator it steps");

  // The estimates CSV as `ctrforce estimate` writes it, for writers in Python (ctrforce live).
  m.def(
      "estimate_csv_header",
      [](int forces, bool uncertainty, int sensors, bool located, bool line) {
        if (forces < 1) throw InputError("estimate_csv_header: need at least one force");
        if (sensors < 0) throw InputError("estimate_csv_header: sensors must be >= 0");
        std::ostringstream os;
        write_estimates_header(os, forces, uncertainty, sensors, located, line);
        return os.str();
      },
      "force_count"_a, "uncertainty"_a, "sensors"_a = 0, "located"_a = false, "line"_a = false,
      "The header line (with newline) of the estimates CSV; uncertainty: the sf* and iekf columns, with the "
      "noise_k column of each of `sensors` sensors; located: the s_k, ss_k columns of located forces; line: "
      "a line load's Fx, Fy, Fz, sFx, sFy, sFz, s_c, ss_c instead of the forces.");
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
