#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulate.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_simulate(py::module_& m) {
  py::class_<Scenario>(m, "Scenario", "Actuator path, loads, sensors and tracker noise (scenarios/*.toml).")
      .def_readwrite("name", &Scenario::name)
      .def_readwrite("samples", &Scenario::samples)
      .def_readwrite("dt", &Scenario::dt)
      .def_readwrite("sensors", &Scenario::sensors)
      .def_readwrite("noise_rms", &Scenario::noise_rms)
      .def_readwrite("noise_seed", &Scenario::noise_seed)
      .def_readwrite("orientations", &Scenario::orientations, "write sensor orientations (qw_k..qz_k)")
      .def_readwrite("orientation_noise_rms", &Scenario::orientation_noise_rms,
                     "RMS angle of the orientation error, rad")
      .def_readwrite("waypoints", &Scenario::waypoints)
      .def("path", &Scenario::path)
      .def("validate", &Scenario::validate, "robot"_a, "source"_a = "scenario");
  m.def("parse_scenario_toml", &parse_scenario_toml, "text"_a, "source"_a = "<string>");
  m.def(
      "load_scenario", [](const std::string& path) { return parse_scenario_toml(read_text_file(path), path); },
      "path"_a);

  py::class_<SimulatedSample>(m, "SimulatedSample")
      .def_readonly("t", &SimulatedSample::t)
      .def_readonly("q", &SimulatedSample::q)
      .def_property_readonly(
          "measured", [](const SimulatedSample& s) { return Eigen::MatrixXd(s.measured.transpose()); },
          "(NS, 3) measured sensor positions (with noise), m")
      .def_property_readonly(
          "measured_orientations",
          [](const SimulatedSample& s) { return Eigen::MatrixXd(s.measured_orientations.transpose()); },
          "(NS, 4) measured orientations qw, qx, qy, qz (scenarios with orientations = true; else (0, 4))")
      .def_property_readonly("true_sensors",
                             [](const SimulatedSample& s) { return Eigen::MatrixXd(s.true_sensors.transpose()); })
      .def_readonly("true_tip", &SimulatedSample::true_tip)
      .def_readonly("true_force", &SimulatedSample::true_force, "resultant of all loads, N")
      .def_readonly("loads", &SimulatedSample::loads)
      .def_readonly("truth", &SimulatedSample::truth, "the Cosserat solution (CosseratResult)")
      .def_readonly("tip_jump_m", &SimulatedSample::tip_jump_m, "tip displacement from the previous sample, m")
      .def_readonly("snapped", &SimulatedSample::snapped,
                    "the stable branch ended here (stability lost or a fold); the robot jumped to the nearest "
                    "stable equilibrium")
      .def_readonly("snap_energy_released_j", &SimulatedSample::snap_energy_released_j,
                    "energy released by the snap, J (0 without one)");

  m.def(
      "simulate",
      [](const Robot& truth_robot, const Scenario& sc, const CosseratOptions& options) {
        std::vector<SimulatedSample> out;
        {
          py::gil_scoped_release release;
          simulate(
              truth_robot, sc, [&](const SimulatedSample& s) { out.push_back(s); }, options);
        }
        return out;
      },
      "truth_robot"_a, "scenario"_a, "options"_a = CosseratOptions{},
      "Cosserat ground truth for every sample of the scenario (list of SimulatedSample).");
}

}  // namespace ctrforce::python
