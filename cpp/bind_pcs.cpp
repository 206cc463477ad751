#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <optional>

#include "bind_arrays.hpp"
#include "bind_options.hpp"
#include "bindings.hpp"
#include "ctrforce/lyapunov.hpp"
#include "ctrforce/pcs.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_pcs(py::module_& m) {
  py::class_<PcsOptions> pcsoptions_cls(m, "PcsOptions", "Options of the PCS model (see docs/options.md).");
  bind_option_fields<PcsOptions>(pcsoptions_cls);
  pcsoptions_cls.def(py::init<>()).def("validate", &PcsOptions::validate, "source"_a = "PcsOptions");

  py::class_<PcsState>(m, "PcsState")
      .def_readonly("tau_L", &PcsState::tau_L, "(n,) distal torsions, 1/m")
      .def_property_readonly(
          "force_points", [](const PcsState& s) { return Eigen::MatrixXd(s.force_points.transpose()); },
          "(NF, 3) force-location positions, m")
      .def_property_readonly(
          "sensor_points", [](const PcsState& s) { return Eigen::MatrixXd(s.sensor_points.transpose()); },
          "(NS, 3) sensor positions, m")
      .def_readonly("tip_position", &PcsState::tip)
      .def_readonly("tip", &PcsState::tip, "(3,) tip position, m (as ShapeResult.tip and Estimate.tip)")
      .def_readonly("converged", &PcsState::converged)
      .def_readonly("fixed_point_iterations", &PcsState::fixed_point_iterations)
      .def_readonly("s", &PcsState::s)
      .def_property_readonly(
          "positions", [](const PcsState& s) { return Eigen::MatrixXd(s.position.transpose()); },
          "(N, 3) backbone samples (when recorded)");

  py::class_<PcsJacobians>(m, "PcsJacobians")
      .def_readonly("J_tauF", &PcsJacobians::J_tauF)
      .def_readonly("J_tautau", &PcsJacobians::J_tautau)
      .def_readonly("J_tauq", &PcsJacobians::J_tauq)
      .def_readonly("J_PF", &PcsJacobians::J_PF)
      .def_readonly("J_Ptau", &PcsJacobians::J_Ptau)
      .def_readonly("J_Pq", &PcsJacobians::J_Pq)
      .def_readonly("Gamma", &PcsJacobians::Gamma);

  // Forces cross the boundary as (NF, 3) arrays; the core uses (3, NF) columns.
  py::class_<PcsModel>(m, "PcsModel", "PCS model with forces and sensors at fractions of beta_1.")
      .def(py::init<Robot, std::vector<double>, std::vector<double>, PcsOptions>(), "robot"_a, "force_fractions"_a,
           "sensor_fractions"_a, "options"_a = PcsOptions{})
      .def(
          "evaluate",
          [](const PcsModel& p, const Actuation& q, const Array& F, const Eigen::VectorXd& tau0) {
            const Eigen::Matrix3Xd f = points_from_rows(F, "forces", p.force_count());
            py::gil_scoped_release release;
            return p.evaluate(q, f, tau0, nullptr, true);
          },
          "actuation"_a, "forces"_a, "tau0"_a, "forces: (NF, 3) N, base frame (or (3,) for one force).")
      .def(
          "solve",
          [](const PcsModel& p, const Actuation& q, const Array& F, std::optional<Eigen::VectorXd> guess) {
            const Eigen::Matrix3Xd f = points_from_rows(F, "forces", p.force_count());
            Eigen::VectorXd tau0 = guess ? *guess : Eigen::VectorXd::Zero(p.robot().tube_count());
            PcsState s = p.solve(q, f, tau0, true);
            return py::make_tuple(s, tau0);
          },
          "actuation"_a, "forces"_a, "tau0"_a = py::none(),
          "Returns (state, tau0) with the distal torsions driven to zero; tau0: optional starting guess "
          "(e.g. the previous sample's).")
      .def(
          "jacobians",
          [](const PcsModel& p, const Actuation& q, const Array& F, const Eigen::VectorXd& tau0) {
            const Eigen::Matrix3Xd f = points_from_rows(F, "forces", p.force_count());
            py::gil_scoped_release release;
            return p.jacobians(q, f, tau0);
          },
          "actuation"_a, "forces"_a, "tau0"_a)
      .def("pcc", &PcsModel::pcc, "actuation"_a, "record"_a = true);

  m.def("pcs_shape", &pcs_shape, "robot"_a, "actuation"_a, "loads"_a, "options"_a = PcsOptions{});
  m.def("pcc_shape", &pcc_shape, "robot"_a, "actuation"_a, "loads"_a = Loads{}, "options"_a = PcsOptions{});

  py::class_<ObserverGain>(m, "ObserverGain")
      .def_readonly("L", &ObserverGain::L)
      .def_readonly("W", &ObserverGain::W)
      .def_readonly("theta", &ObserverGain::theta)
      .def_readonly("lyapunov_residual", &ObserverGain::lyapunov_residual);
  m.def(
      "solve_lyapunov", [](const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) { return solve_lyapunov(A, Q).X; },
      "A"_a, "Q"_a, "X solving A^T X + X A = Q (Bartels-Stewart).");
  m.def("observer_gain", &observer_gain, "A"_a, "C"_a, "theta"_a);
}

}  // namespace ctrforce::python
