#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_robot(py::module_& m) {
  py::class_<Tube>(m, "Tube", "One precurved tube (SI units; curved part is distal).")
      .def(py::init([](double od, double id, double ls, double lc, double E, double G, double k) {
             return Tube{od, id, ls, lc, E, G, k};
           }),
           "outer_diameter"_a, "inner_diameter"_a, "straight_length"_a, "curved_length"_a, "youngs_modulus"_a,
           "shear_modulus"_a, "precurvature"_a)
      .def_readwrite("outer_diameter", &Tube::outer_diameter)
      .def_readwrite("inner_diameter", &Tube::inner_diameter)
      .def_readwrite("straight_length", &Tube::straight_length)
      .def_readwrite("curved_length", &Tube::curved_length)
      .def_readwrite("youngs_modulus", &Tube::youngs_modulus)
      .def_readwrite("shear_modulus", &Tube::shear_modulus)
      .def_readwrite("precurvature", &Tube::precurvature)
      .def_property_readonly("length", &Tube::length)
      .def_property_readonly("bending_stiffness", &Tube::bending_stiffness)
      .def_property_readonly("torsional_stiffness", &Tube::torsional_stiffness)
      .def("__repr__", [](const Tube& t) {
        return "Tube(od=" + Robot::num(t.outer_diameter) + ", id=" + Robot::num(t.inner_diameter) +
               ", length=" + Robot::num(t.length()) + ", precurvature=" + Robot::num(t.precurvature) + ")";
      });

  py::class_<Robot>(m, "Robot", "Tubes innermost first, optional sensor fractions.")
      .def(py::init([](std::vector<Tube> tubes, std::vector<double> sensors, std::string name) {
             Robot r{std::move(name), std::move(tubes), std::move(sensors)};
             r.validate();
             return r;
           }),
           "tubes"_a, "sensor_fractions"_a = std::vector<double>{}, "name"_a = "")
      .def_readwrite("name", &Robot::name)
      .def_readwrite("tubes", &Robot::tubes)
      .def_readwrite("sensor_fractions", &Robot::sensor_fractions)
      .def_property_readonly("tube_count", &Robot::tube_count)
      .def("validate", &Robot::validate, "source"_a = "robot");

  m.def("load_robot", &load_robot, "path"_a, "Load and validate a robot TOML file (README, File formats).");
  m.def("parse_robot_toml", &parse_robot_toml, "text"_a, "source"_a = "<string>");

  py::class_<Actuation>(m, "Actuation", "alpha (n,) rad, beta (n,) m exterior lengths, innermost first.")
      .def(py::init<Eigen::VectorXd, Eigen::VectorXd>(), "alpha"_a, "beta"_a)
      .def_readwrite("alpha", &Actuation::alpha)
      .def_readwrite("beta", &Actuation::beta)
      .def_property_readonly("q", &Actuation::q)
      .def_static("from_q", &Actuation::from_q, "q"_a, "tube_count"_a = -1,
                  "Split q = [alpha; beta] (2n,); tube_count >= 0 also checks the length.")
      .def("validate", &Actuation::validate, "robot"_a, "source"_a = "actuation");

  m.def("transition_points", &transition_points, "robot"_a, "actuation"_a,
        "Sorted transition points in [0, beta_1] (m).");

  py::class_<Loads>(m, "Loads", "Point and uniform distributed forces, base frame.")
      .def(py::init<>())
      .def_static("tip", &Loads::tip, "force"_a, "robot_length"_a)
      .def(
          "add_point_force",
          [](Loads& l, double s, const Eigen::Vector3d& f) -> Loads& {
            l.point_forces.push_back({s, f});
            return l;
          },
          "s"_a, "force"_a, py::return_value_policy::reference_internal)
      .def(
          "add_distributed_force",
          [](Loads& l, double s0, double s1, const Eigen::Vector3d& w) -> Loads& {
            l.distributed_forces.push_back({s0, s1, w});
            return l;
          },
          "s_begin"_a, "s_end"_a, "force_per_length"_a, py::return_value_policy::reference_internal)
      .def("internal_force", &Loads::internal_force, "s"_a, "Internal force n(s) (N): all loads distal to s.")
      .def("scaled", &Loads::scaled, "factor"_a)
      .def_property_readonly("point_forces",
                             [](const Loads& l) {
                               py::list out;
                               for (const auto& f : l.point_forces) out.append(py::make_tuple(f.s, f.force_world));
                               return out;
                             })
      .def("validate", &Loads::validate, "robot_length"_a, "source"_a = "loads");
}

}  // namespace ctrforce::python
