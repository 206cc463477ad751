#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "ctrforce/simulation/shape.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_shape(py::module_& m) {
  py::enum_<ShapeModelKind>(m, "ShapeModelKind", "Which model computes a shape.")
      .value("Cosserat", ShapeModelKind::Cosserat, "exact Cosserat rod (any loads)")
      .value("Pcs", ShapeModelKind::Pcs, "the paper's PCS model (point forces)")
      .value("Pcc", ShapeModelKind::Pcc, "unloaded, torsionally rigid PCC baseline (no loads)");

  py::class_<ShapeOptions>(m, "ShapeOptions", "Options of the models behind ctrforce.shape().")
      .def(py::init<>(), "The defaults (docs/options.md).")
      .def_readwrite("cosserat", &ShapeOptions::cosserat, "CosseratOptions of the exact model")
      .def_readwrite("pcs", &ShapeOptions::pcs, "PcsOptions of the PCS and PCC models")
      .def("__repr__", [](const ShapeOptions& o) {
        return "ShapeOptions(cosserat=" + std::string(py::repr(py::cast(o.cosserat))) +
               ", pcs=" + std::string(py::repr(py::cast(o.pcs))) + ")";
      });

  py::class_<ShapeResult>(m, "ShapeResult", "A backbone from any model; arrays are copies.")
      .def_readonly("model", &ShapeResult::model, "ShapeModelKind that computed it")
      .def_readonly("s", &ShapeResult::s, "(N,) arc length, m")
      .def_property_readonly(
          "positions", [](const ShapeResult& r) { return Eigen::MatrixXd(r.positions.transpose()); },
          "(N, 3) backbone positions, base frame, m")
      .def_readonly("rotations", &ShapeResult::rotations, "N (3, 3) Bishop frames R_base_bishop")
      .def_readonly("tip", &ShapeResult::tip, "(3,) tip position, m")
      .def_readonly("converged", &ShapeResult::converged, "the model found an equilibrium")
      .def_readonly("residual", &ShapeResult::residual,
                    "equilibrium residual, 1/m (Cosserat shooting residual, PCS distal torsion, 0 for PCC)")
      .def_readonly("message", &ShapeResult::message, "why it did not converge (empty on success)")
      .def_readonly("stability", &ShapeResult::stability, "CosseratStability (computed only by the Cosserat model)")
      .def_readonly("energy", &ShapeResult::energy, "total potential energy, J (Cosserat; NaN otherwise)")
      .def("__repr__", [](const ShapeResult& r) {
        return std::string("ShapeResult(model=") + to_string(r.model) + ", samples=" + std::to_string(r.s.size()) +
               ", tip=" + detail::format_vector(r.tip) + ", converged=" + (r.converged ? "True" : "False") + ")";
      });

  m.def(
      "shape",
      [](const Robot& robot, const Actuation& q, const Loads& loads, ShapeModelKind model,
         const ShapeOptions& options) { return compute_shape(model, robot, q, loads, options); },
      "robot"_a, "actuation"_a, "loads"_a = Loads{}, "model"_a = ShapeModelKind::Cosserat, "options"_a = ShapeOptions{},
      py::call_guard<py::gil_scoped_release>(),
      "Shape of the robot at an actuation under loads with the chosen model (ShapeModelKind).");
  m.def(
      "equilibria",
      [](const Robot& robot, const Actuation& q, const Loads& loads, const CosseratOptions& options) {
        return cosserat_equilibria(robot, q, loads, options);
      },
      "robot"_a, "actuation"_a, "loads"_a = Loads{}, "options"_a = CosseratOptions{},
      py::call_guard<py::gil_scoped_release>(),
      "Every equilibrium (exact model) the branch search finds, with stability and energy, lowest energy first.");
}

}  // namespace ctrforce::python
