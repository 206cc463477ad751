// The estimator driver's results (estimator/trajectory.hpp): a Trajectory of arrays and the
// warnings about implausible measurements. Estimator.run and EstimatorSession: bind_estimator.cpp.
#include <string>
#include <vector>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bindings.hpp"
#include "ctrforce/estimator/trajectory.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_run(py::module_& m) {
  py::class_<SampleWarning>(m, "SampleWarning",
                            "An implausible measurement at one sample (ctrforce estimate's warnings).")
      .def_readonly("sample", &SampleWarning::sample, "1-based sample of the run")
      .def_readonly("line", &SampleWarning::line, "1-based line in the log (0: not from a file)")
      .def_readonly("message", &SampleWarning::message, "what is implausible, and what to check")
      .def(py::pickle([](const SampleWarning& w) { return py::make_tuple(w.sample, w.line, w.message); },
                      [](const py::tuple& t) {
                        if (t.size() != 3) throw InputError("SampleWarning: a pickled warning has 3 values");
                        return SampleWarning{t[0].cast<long>(), t[1].cast<long>(), t[2].cast<std::string>()};
                      }))
      .def("__repr__", [](const SampleWarning& w) {
        return "SampleWarning(sample " + std::to_string(w.sample) + ": " + w.message + ")";
      });

  using T = Trajectory;
  py::class_<T>(m, "Trajectory",
                "The estimates of a run (Estimator.run), one row per sample: forces with their error bars, tip, "
                "estimated sensors, status, the learned noise, the kept backbones and the warnings.")
      .def_readonly("samples", &T::samples, "samples processed")
      .def("__len__", &T::rows)
      .def_readonly("error_bars", &T::error_bars, "whether the method reports covariances (iekf)")
      .def_readonly("t", &T::t, "(N,) s")
      .def_property_readonly(
          "forces", [](const T& r) { return row_blocks(r.forces, 3); }, "(N, NF, 3) estimated forces, base frame, N")
      .def_property_readonly(
          "force_std", [](const T& r) { return row_blocks(r.force_std, 3); },
          "(N, NF, 3) 1-sigma of each force component, N (zeros without error bars)")
      .def_property_readonly("resultant_force", &T::resultant_force, "(N, 3) the sum of the forces, N")
      .def_readonly("resultant_force_std", &T::resultant_force_std, "(N, 3) 1-sigma of the resultant, N")
      .def_readonly("locations", &T::locations,
                    "(N, NF) arc length of each located force from the base, m (locate_forces; (N, 0) otherwise)")
      .def_readonly("location_std", &T::location_std, "(N, NF) 1-sigma of locations, m ((N, 0) without)")
      .def_readonly("centroid", &T::centroid,
                    "(N,) a line load's centroid: the arc length its resultant acts at, m ((0,) otherwise)")
      .def_readonly("centroid_std", &T::centroid_std, "(N,) 1-sigma of centroid, m ((0,) without a line load)")
      .def_readonly("load_s", &T::load_s, "(N, K) a line load's basis nodes, arc length from the base, m")
      .def_property_readonly(
          "load_profile", [](const T& r) { return row_blocks(r.load_profile, 3); },
          "(N, K, 3) a line load's estimated load per length at its nodes, base frame, N/m")
      .def_readonly("tau0", &T::tau0, "(N, n) estimated proximal torsions, 1/m")
      .def_readonly("tip", &T::tip, "(N, 3) estimated tip position, m")
      .def_property_readonly(
          "sensors", [](const T& r) { return row_blocks(r.sensors, 3); }, "(N, NS, 3) estimated sensor positions, m")
      .def_readonly("residual", &T::residual, "(N,) RMS measured - estimated sensor distance, m")
      .def_readonly("status", &T::status, "(N) SampleStatus of each sample")
      .def_readonly("position_noise", &T::position_noise,
                    "(N, NS) tracker noise per sensor the iekf weighed by, m per coordinate ((N, 0) for kpcs)")
      .def_readonly("omega_F", &T::omega_F, "(N,) force intensity of the iekf's prediction, N/sqrt(s)")
      .def_readonly("normalized_innovation", &T::normalized_innovation, "(N,) NIS per measurement (iekf)")
      .def_readonly(
          "weakest_singular_value", &T::weakest_singular_value,
          "(N,) identifiability: the smallest singular value of the whitened force Jacobian (0: not computed)")
      .def_readonly("update_seconds", &T::update_seconds, "(N,) wall time of each update, s")
      .def_readonly("shape_rows", &T::shape_rows, "rows (0-based) whose estimated backbone is kept")
      .def_readonly("shapes", &T::shapes, "the estimated backbones (PcsState) of shape_rows")
      .def_readonly("warnings", &T::warnings, "SampleWarning for each implausible measurement, in order")
      .def(py::pickle(
          [](const T& r) {
            return py::make_tuple(r.samples, r.error_bars, r.t, r.forces, r.force_std, r.resultant_force_std, r.tau0,
                                  r.tip, r.sensors, r.residual, r.status, r.position_noise, r.omega_F,
                                  r.normalized_innovation, r.weakest_singular_value, r.update_seconds, r.shape_rows,
                                  r.shapes, r.warnings, r.locations, r.location_std, r.centroid, r.centroid_std,
                                  r.load_s, r.load_profile);
          },
          [](const py::tuple& t) {
            if (t.size() != 25) throw InputError("Trajectory: a pickled trajectory has 25 values");
            T r;
            r.samples = t[0].cast<long>();
            r.error_bars = t[1].cast<bool>();
            r.t = t[2].cast<Eigen::VectorXd>();
            r.forces = t[3].cast<Eigen::MatrixXd>();
            r.force_std = t[4].cast<Eigen::MatrixXd>();
            r.resultant_force_std = t[5].cast<Eigen::MatrixXd>();
            r.tau0 = t[6].cast<Eigen::MatrixXd>();
            r.tip = t[7].cast<Eigen::MatrixXd>();
            r.sensors = t[8].cast<Eigen::MatrixXd>();
            r.residual = t[9].cast<Eigen::VectorXd>();
            r.status = t[10].cast<std::vector<SampleStatus>>();
            r.position_noise = t[11].cast<Eigen::MatrixXd>();
            r.omega_F = t[12].cast<Eigen::VectorXd>();
            r.normalized_innovation = t[13].cast<Eigen::VectorXd>();
            r.weakest_singular_value = t[14].cast<Eigen::VectorXd>();
            r.update_seconds = t[15].cast<Eigen::VectorXd>();
            r.shape_rows = t[16].cast<std::vector<long>>();
            r.shapes = t[17].cast<std::vector<PcsState>>();
            r.warnings = t[18].cast<std::vector<SampleWarning>>();
            r.locations = t[19].cast<Eigen::MatrixXd>();
            r.location_std = t[20].cast<Eigen::MatrixXd>();
            r.centroid = t[21].cast<Eigen::VectorXd>();
            r.centroid_std = t[22].cast<Eigen::VectorXd>();
            r.load_s = t[23].cast<Eigen::MatrixXd>();
            r.load_profile = t[24].cast<Eigen::MatrixXd>();
            return r;
          }))
      .def("__repr__", [](const T& r) {
        return "Trajectory(" + std::to_string(r.samples) + " samples, " + std::to_string(r.forces.cols() / 3) +
               " forces, " + std::to_string(r.warnings.size()) + " warnings)";
      });
}

}  // namespace ctrforce::python
