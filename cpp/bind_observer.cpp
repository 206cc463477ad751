#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bind_options.hpp"
#include "bindings.hpp"
#include "ctrforce/observer.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_observer(py::module_& m) {
  py::enum_<Switching>(m, "Switching").value("Dwell", Switching::Dwell).value("State", Switching::State);

  py::class_<ObserverOptions> observeroptions_cls(m, "ObserverOptions",
                                                  "Options of the KPCS observer (see docs/options.md).");
  bind_option_fields<ObserverOptions>(observeroptions_cls);
  observeroptions_cls.def(py::init<>())
      .def_readwrite("switching", &ObserverOptions::switching, "dwell time only, or also state-based switching")
      .def("validate", &ObserverOptions::validate, "source"_a = "observer options");

  py::class_<ObserverMode>(m, "ObserverMode")
      .def_readonly("index", &ObserverMode::index)
      .def_readonly("first_sample", &ObserverMode::first_sample)
      .def_readonly("A", &ObserverMode::A)
      .def_readonly("C", &ObserverMode::C)
      .def_readonly("L", &ObserverMode::L)
      .def_readonly("theta", &ObserverMode::theta)
      .def_readonly("force_damping", &ObserverMode::force_damping)
      .def_readonly("max_real_eig_design", &ObserverMode::max_real_eig_design)
      .def_readonly("max_real_eig_closed_loop", &ObserverMode::max_real_eig_closed_loop)
      .def_property_readonly(
          "theorem3_k", [](const ObserverMode& m) { return theorem3(m).k; },
          "Theorem 3: ||L^T W|| / lambda_max(W), W from the Theorem's Lyapunov equation")
      .def_property_readonly(
          "theorem3_rhs", [](const ObserverMode& m) { return theorem3(m).rhs; },
          "Theorem 3: 0.5 + theta lambda_min(W) / lambda_max(W)")
      .def(
          "theorem3_holds", [](const ObserverMode& m, double a11, double a21) { return theorem3(m).holds(a11, a21); },
          "a11"_a, "a21"_a, "Theorem 3's condition a11 + k a21 < rhs for this mode");

  py::class_<Estimate>(m, "Estimate")
      .def_readonly("t", &Estimate::t)
      .def_readonly("sample", &Estimate::sample)
      .def_property_readonly(
          "forces", [](const Estimate& e) { return Eigen::MatrixXd(e.forces.transpose()); },
          "(NF, 3) estimated forces, base frame, N")
      .def_readonly("tau0", &Estimate::tau0)
      .def_readonly("tip", &Estimate::tip)
      .def_property_readonly(
          "sensors", [](const Estimate& e) { return Eigen::MatrixXd(e.sensors.transpose()); },
          "(NS, 3) estimated sensor positions, m")
      .def_readonly("residual", &Estimate::residual)
      .def_readonly("distal_torsion", &Estimate::distal_torsion)
      .def_readonly("force_diffusion", &Estimate::force_diffusion)
      .def_readonly("mode", &Estimate::mode);

  py::class_<Estimator>(m, "Estimator", "Streaming KPCS force and shape estimator (one per thread).")
      .def(py::init<Robot, std::vector<double>, std::vector<double>, ObserverOptions, PcsOptions>(), "robot"_a,
           "force_fractions"_a, "sensor_fractions"_a, "options"_a = ObserverOptions{}, "pcs_options"_a = PcsOptions{})
      .def(
          "update",
          [](Estimator& e, double t, const Actuation& q, const Array& measured) {
            const Eigen::Matrix3Xd m = points_from_rows(measured, "measured", e.model().sensor_count());
            py::gil_scoped_release release;
            return e.update(t, q, m);
          },
          "t"_a, "actuation"_a, "measured"_a, "One sample: measured is (NS, 3) in the base frame (m).")
      .def(
          "run",
          [](Estimator& e, const Eigen::VectorXd& t, const Eigen::MatrixXd& q, const Eigen::MatrixXd& measured) {
            const Eigen::Index N = t.size(), nf = e.model().force_count(), ns = e.model().sensor_count();
            if (q.rows() != N || measured.rows() != N || measured.cols() != 3 * ns)
              throw InputError("Estimator.run: expected t (N,), q (N, 2n) and measured (N, 3*NS) with NS = " +
                               std::to_string(ns));
            Eigen::MatrixXd forces(N, 3 * nf), tips(N, 3);
            Eigen::VectorXd residual(N);
            {
              py::gil_scoped_release release;
              for (Eigen::Index k = 0; k < N; ++k) {
                const Eigen::VectorXd row = measured.row(k).transpose();
                const Estimate est = e.update(t(k), Actuation::from_q(q.row(k).transpose()),
                                              Eigen::Map<const Eigen::Matrix3Xd>(row.data(), 3, ns));
                forces.row(k) = Eigen::Map<const Eigen::RowVectorXd>(est.forces.data(), 3 * nf);
                tips.row(k) = est.tip.transpose();
                residual(k) = est.residual;
              }
            }
            py::dict out;
            out["forces"] = forces;
            out["tip"] = tips;
            out["residual"] = residual;
            return out;
          },
          "t"_a, "q"_a, "measured"_a,
          "All samples in C++: t (N,), q (N, 2n), measured (N, 3*NS) as x_1,y_1,z_1,x_2,...; returns a dict "
          "with forces (N, 3*NF), tip (N, 3), residual (N,).")
      .def("shape", &Estimator::shape, "Dense estimated backbone at the last sample.")
      .def("reset", &Estimator::reset)
      .def_property_readonly("mode", &Estimator::mode)
      .def_property_readonly("samples", &Estimator::samples);
}

}  // namespace ctrforce::python
