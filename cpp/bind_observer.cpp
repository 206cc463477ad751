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

void bind_observer(py::module_& m) {
  py::enum_<Switching>(m, "Switching", "When the kpcs observer re-linearises (ObserverOptions.switching).")
      .value("Dwell", Switching::Dwell, "every dwell_samples samples")
      .value("State", Switching::State,
             "also when the force, rotation or insertion moved past its state_switch_* threshold");
  py::enum_<EstimatorMethod>(m, "EstimatorMethod", "Estimation method (ObserverOptions.method).")
      .value("Iekf", EstimatorMethod::Iekf, "iterated extended Kalman estimator on the KPCS model")
      .value("Kpcs", EstimatorMethod::Kpcs, "the paper's switched observer (eq. 18, Theorem 3)");
  py::enum_<SampleStatus>(m, "SampleStatus", "How a sample's estimate came about.")
      .value("Ok", SampleStatus::Ok, "updated from the measurement")
      .value("Predicted", SampleStatus::Predicted, "no usable measurement (NaN positions): predicted through")
      .value("NoEquilibrium", SampleStatus::NoEquilibrium, "no step reached an equilibrium: estimate held");

  py::class_<ObserverOptions> observeroptions_cls(m, "ObserverOptions",
                                                  "Options of the KPCS observer (see docs/options.md).");
  bind_option_fields<ObserverOptions>(observeroptions_cls);
  observeroptions_cls.def(py::init<>(), "The defaults (docs/options.md).")
      .def_readwrite("switching", &ObserverOptions::switching, "dwell time only, or also state-based switching")
      .def_readwrite("method", &ObserverOptions::method, "estimation method: EstimatorMethod.Iekf (default) or Kpcs")
      .def("validate", &ObserverOptions::validate, "source"_a = "observer options",
           "Raise InputError naming source and the key.");

  py::class_<ObserverMode>(m, "ObserverMode",
                           "One linearisation of the kpcs switched observer, its gain and Theorem 3 figures.")
      .def_readonly("index", &ObserverMode::index, "mode number, 0 first")
      .def_readonly("first_sample", &ObserverMode::first_sample, "sample at which the mode began")
      .def_readonly("A", &ObserverMode::A, "state matrix, scaled coordinates")
      .def_readonly("C", &ObserverMode::C, "output matrix, scaled coordinates (with the force-prior rows)")
      .def_readonly("L", &ObserverMode::L, "observer gain of this mode")
      .def_readonly("theta", &ObserverMode::theta, "decay rate used, 1/s (raised above -min Re eig(A) when needed)")
      .def_readonly("force_damping", &ObserverMode::force_damping,
                    "damping weight this mode used (ObserverOptions.force_damping, scheduled)")
      .def_readonly("max_real_eig_design", &ObserverMode::max_real_eig_design,
                    "max Re eig(A - L C) of the design, 1/s (<= -theta)")
      .def_readonly("max_real_eig_closed_loop", &ObserverMode::max_real_eig_closed_loop,
                    "max Re eig of the error dynamics actually achieved, 1/s (< 0)")
      .def_property_readonly(
          "theorem3_k", [](const ObserverMode& m) { return theorem3(m).k; },
          "Theorem 3: ||L^T W|| / lambda_max(W), W from the Theorem's Lyapunov equation")
      .def_property_readonly(
          "theorem3_rhs", [](const ObserverMode& m) { return theorem3(m).rhs; },
          "Theorem 3: 0.5 + theta lambda_min(W) / lambda_max(W)")
      .def(
          "theorem3_holds", [](const ObserverMode& m, double a11, double a21) { return theorem3(m).holds(a11, a21); },
          "a11"_a, "a21"_a, "Theorem 3's condition a11 + k a21 < rhs for this mode")
      .def("__repr__", [](const ObserverMode& o) {
        return "ObserverMode(index=" + std::to_string(o.index) + ", first_sample=" + std::to_string(o.first_sample) +
               ", theta=" + Robot::num(o.theta) + ")";
      });

  py::class_<LineLoadEstimate>(m, "LineLoadEstimate",
                               "A line load at one sample (--forces line[:K]): resultant, centroid, profile.")
      .def_readonly("resultant", &LineLoadEstimate::resultant, "(3,) the load's resultant, base frame, N")
      .def_readonly("resultant_std", &LineLoadEstimate::resultant_std, "(3,) its 1-sigma, N (zeros for kpcs)")
      .def_readonly("centroid", &LineLoadEstimate::centroid,
                    "arc length from the base at which the resultant acts, m (s_c)")
      .def_readonly("centroid_std", &LineLoadEstimate::centroid_std,
                    "its 1-sigma, m (at most 0.3 of the length: a load too small to place)")
      .def_readonly("node_s", &LineLoadEstimate::node_s, "(K,) the basis nodes' arc lengths, m")
      .def_property_readonly(
          "profile", [](const LineLoadEstimate& e) { return Eigen::MatrixXd(e.profile.transpose()); },
          "(K, 3) the load per length at the nodes, base frame, N/m (linear between)")
      .def("__repr__", [](const LineLoadEstimate& e) {
        return "LineLoadEstimate(resultant=" + detail::format_vector(e.resultant) +
               " N, centroid=" + Robot::num(e.centroid) + " m)";
      });

  py::class_<Estimate>(m, "Estimate", "The estimate at one sample (forces, torsions, shape, error bars).")
      .def_readonly("t", &Estimate::t, "sample time, s")
      .def_readonly("sample", &Estimate::sample, "sample index, 0 first")
      .def_property_readonly(
          "forces", [](const Estimate& e) { return Eigen::MatrixXd(e.forces.transpose()); },
          "(NF, 3) estimated forces, base frame, N")
      .def_readonly("tau0", &Estimate::tau0, "(n,) estimated proximal torsions, 1/m")
      .def_readonly("tip", &Estimate::tip, "(3,) estimated tip position, base frame, m")
      .def_property_readonly(
          "sensors", [](const Estimate& e) { return Eigen::MatrixXd(e.sensors.transpose()); },
          "(NS, 3) estimated sensor positions, m")
      .def_readonly("residual", &Estimate::residual, "RMS distance measured vs estimated sensors, m")
      .def_readonly("distal_torsion", &Estimate::distal_torsion, "max |tau_L| (0 at equilibrium), 1/m")
      .def_readonly("force_diffusion", &Estimate::force_diffusion,
                    "||Omega_F|| (paper eq. 12) at this sample, N/sqrt(s)")
      .def_readonly("mode", &Estimate::mode, "kpcs observer mode index (0 for iekf)")
      .def_readonly("status", &Estimate::status, "SampleStatus: ok, predicted (dropout) or no-equilibrium (held)")
      .def_readonly("force_covariance", &Estimate::force_covariance,
                    "(3 NF, 3 NF) covariance of the stacked forces, N^2, with the allowance for model error "
                    "(ObserverOptions.model_uncertainty; iekf; empty for kpcs)")
      .def_property_readonly(
          "force_std", [](const Estimate& e) { return Eigen::MatrixXd(e.force_std().transpose()); },
          "(NF, 3) standard deviations of the forces, N (iekf; zeros for kpcs)")
      .def_readonly("locations", &Estimate::locations,
                    "(NF,) arc length of each located force from the base, m (ObserverOptions.locate_forces; empty "
                    "otherwise)")
      .def_readonly("location_std", &Estimate::location_std, "(NF,) 1-sigma of locations, m (empty without)")
      .def_property_readonly(
          "line", [](const Estimate& e) -> py::object { return e.line.empty() ? py::none() : py::cast(e.line); },
          "LineLoadEstimate of a line load (Estimator.line_load; forces then are its basis coefficients), or None")
      .def_property_readonly("resultant_force_std", &Estimate::resultant_force_std,
                             "(3,) standard deviation of the resultant force (the sum of the forces), N (iekf; zeros "
                             "for kpcs)")
      .def_readonly("normalized_innovation", &Estimate::normalized_innovation,
                    "nu^T S^-1 nu / (3 NS) at the prior: ~1 when position_noise and omega_F fit the data")
      .def_readonly("position_noise", &Estimate::position_noise,
                    "(NS) tracker noise per sensor the iekf weighed this sample by, m per coordinate: learned "
                    "when ObserverOptions.position_noise is 0 (the default), else that value (empty for kpcs)")
      .def_readonly("omega_F", &Estimate::omega_F,
                    "force random-walk intensity of the iekf's prediction, N/sqrt(s): learned when "
                    "ObserverOptions.omega_F is 0 (the default), else that value (0 for kpcs)")
      .def_readonly("weakest_singular_value", &Estimate::weakest_singular_value,
                    "smallest singular value of the whitened force Jacobian (identifiability, 1/N)")
      .def_readonly("weakest_direction", &Estimate::weakest_direction,
                    "(3 NF) unit force direction the sensors see least (paper sec. 5.5)")
      .def("__repr__", [](const Estimate& e) {
        return "Estimate(sample=" + std::to_string(e.sample) + ", t=" + Robot::num(e.t) + ", forces=" +
               detail::format_vector(Eigen::Map<const Eigen::VectorXd>(e.forces.data(), e.forces.size())) +
               ", status=" + status_name(e.status) + ")";
      });
}

}  // namespace ctrforce::python
