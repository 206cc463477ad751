#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>

#include "bind_arrays.hpp"
#include "bindings.hpp"
#include "ctrforce/io.hpp"
#include "ctrforce/simulation/simulate.hpp"
#include "ctrforce/simulation/workspace_sweep.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_simulate(py::module_& m) {
  py::class_<Scenario>(m, "Scenario", "Actuator path, loads, sensors and tracker noise (scenarios/*.toml).")
      .def_readwrite("name", &Scenario::name, "scenario name")
      .def_readwrite("samples", &Scenario::samples, "number of samples (with waypoints; a step path sets its own)")
      .def_readwrite("dt", &Scenario::dt, "sample period, s")
      .def_readwrite("sensors", &Scenario::sensors, "tracked points as fractions of beta_1")
      .def_readwrite("noise_rms_3d", &Scenario::noise_rms_3d, "RMS of the 3-D position error per sensor, m")
      .def_readwrite("noise_seed", &Scenario::noise_seed, "seed of the tracker noise")
      .def_readwrite("orientations", &Scenario::orientations, "write sensor orientations (qw_k..qz_k)")
      .def_readwrite("orientation_noise_rms_3d", &Scenario::orientation_noise_rms_3d,
                     "RMS angle of the orientation error, rad")
      .def_readwrite("waypoints", &Scenario::waypoints, "actuator path: list of q = [alpha; beta] (2n,)")
      .def(py::pickle([](const Scenario& sc) { return format_scenario_toml(sc); },
                      [](const std::string& text) { return parse_scenario_toml(text, "<pickled scenario>"); }))
      .def("path", &Scenario::path, "The actuations q (2n,) of every sample, in order.")
      .def("validate", &Scenario::validate, "robot"_a, "source"_a = "scenario",
           "Raise InputError naming source and the key if the scenario does not fit the robot.")
      .def("__repr__", [](const Scenario& s) {
        return "Scenario(name=\"" + s.name + "\", samples=" + std::to_string(s.samples) + ", dt=" + Robot::num(s.dt) +
               ", loads=" + std::to_string(s.loads.size()) + ", sensors=" + std::to_string(s.sensors.size()) + ")";
      });
  m.def("format_scenario_toml", &format_scenario_toml, "scenario"_a, "header"_a = "",
        "The scenario file (TOML) of a Scenario: every key, reading back to the same scenario; header lines "
        "become comments.");
  m.def("parse_scenario_toml", &parse_scenario_toml, "text"_a, "source"_a = "<string>",
        "Parse a scenario from TOML text; errors name source and the key.");
  m.def(
      "load_scenario",
      [](const std::filesystem::path& path) {
        return parse_scenario_toml(read_text_file(path.string()), path.string());
      },
      "path"_a, "Load a scenario TOML file (docs: File formats, Scenario).");

  py::class_<SimulatedSample>(m, "SimulatedSample", "One simulated tracker sample with its Cosserat ground truth.")
      .def_readonly("t", &SimulatedSample::t, "sample time, s")
      .def_readonly("q", &SimulatedSample::q, "(2n,) actuation [alpha; beta]")
      .def_property_readonly(
          "measured", [](const SimulatedSample& s) { return Eigen::MatrixXd(s.measured.transpose()); },
          "(NS, 3) measured sensor positions (with noise), m")
      .def_property_readonly(
          "measured_orientations",
          [](const SimulatedSample& s) { return Eigen::MatrixXd(s.measured_orientations.transpose()); },
          "(NS, 4) measured orientations qw, qx, qy, qz (scenarios with orientations = true; else (0, 4))")
      .def_property_readonly(
          "true_sensors", [](const SimulatedSample& s) { return Eigen::MatrixXd(s.true_sensors.transpose()); },
          "(NS, 3) true sensor positions, m")
      .def_readonly("true_tip", &SimulatedSample::true_tip, "(3,) true tip position, m")
      .def_readonly("true_force", &SimulatedSample::true_force, "resultant of all loads, N")
      .def_readonly("loads", &SimulatedSample::loads, "the Loads applied at this sample")
      .def_readonly("truth", &SimulatedSample::truth, "the Cosserat solution (CosseratResult)")
      .def_readonly("tip_jump_m", &SimulatedSample::tip_jump_m, "tip displacement from the previous sample, m")
      .def_readonly("snapped", &SimulatedSample::snapped,
                    "the stable branch ended here (stability lost or a fold); the robot jumped to the nearest "
                    "stable equilibrium")
      .def_readonly("snap_energy_released_j", &SimulatedSample::snap_energy_released_j,
                    "energy released by the snap, J (0 without one)")
      .def("__repr__", [](const SimulatedSample& s) {
        return "SimulatedSample(t=" + Robot::num(s.t) + ", true_tip=" + detail::format_vector(s.true_tip) +
               ", true_force=" + detail::format_vector(s.true_force) + ")";
      });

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
  m.def(
      "simulate_sweep",
      [](const Robot& truth_robot, const Eigen::MatrixXd& q, std::vector<double> sensors,
         const std::optional<TrackerFrame>& tracker, double noise_rms_3d, unsigned seed,
         const std::optional<Eigen::Vector3d>& tip_force, const CosseratOptions& options) {
        WorkspaceSweepOptions o;
        o.sensors = std::move(sensors);
        if (tracker) o.frame = *tracker;
        o.noise_rms_3d = noise_rms_3d;
        o.seed = seed;
        if (tip_force) o.tip_force = *tip_force;
        WorkspaceSweep w;
        {
          py::gil_scoped_release release;
          w = simulate_sweep(truth_robot, q, o, options);
        }
        return py::make_tuple(w.encoders, row_blocks(w.measured, 3), row_blocks(w.truth, 3));
      },
      "truth_robot"_a, "q"_a, "sensors"_a, "tracker"_a = py::none(), "noise_rms_3d"_a = 0.0, "seed"_a = 0,
      "tip_force"_a = py::none(), "options"_a = CosseratOptions{},
      "What a tracker records at independent configurations q (N, 2n, model conventions) of the true robot, each "
      "solved afresh on its stable branch: (encoders (N, 2n), measured (N, NS, 3), truth (N, NS, 3)) in the "
      "tracker's frame and units (`tracker`: its registration, units, sensor offsets, encoder zeros), noise of 3-D "
      "RMS noise_rms_3d m per sensor, a known tip force (N, base frame). ConvergenceError names the configuration "
      "without a stable equilibrium.");
  m.def(
      "simulated_tracker_log",
      [](const std::vector<SimulatedSample>& samples, bool orientations, const std::string& source) {
        return simulated_tracker_log(samples, orientations, source);
      },
      "samples"_a, "orientations"_a = true, "source"_a = "<simulation>",
      "What the tracker saw of simulated samples (ctrforce.simulate), as a TrackerLog in the base frame and in m: "
      "the estimator's input (Estimator.run). orientations: the measured sensor orientations, where the scenario "
      "writes them.");
}

}  // namespace ctrforce::python
