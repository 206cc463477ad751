#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <optional>

#include "bind_arrays.hpp"
#include "bind_options.hpp"
#include "bindings.hpp"
#include "ctrforce/estimator/lyapunov.hpp"
#include "ctrforce/pcs.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_pcs(py::module_& m) {
  py::class_<PcsOptions> pcsoptions_cls(m, "PcsOptions", "Options of the PCS model (see docs/options.md).");
  bind_option_fields<PcsOptions>(pcsoptions_cls);
  pcsoptions_cls.def(py::init<>(), "The defaults (docs/options.md).")
      .def("validate", &PcsOptions::validate, "source"_a = "PcsOptions", "Raise InputError naming source and the key.");

  py::class_<PcsState>(m, "PcsState",
                       "One PCS evaluation: torsions, force and sensor positions, optional dense backbone.")
      .def_readonly("tau_L", &PcsState::tau_L, "(n,) distal torsions, 1/m")
      .def_property_readonly(
          "force_points", [](const PcsState& s) { return Eigen::MatrixXd(s.force_points.transpose()); },
          "(NF, 3) force-location positions, m")
      .def_property_readonly(
          "force_tangents", [](const PcsState& s) { return Eigen::MatrixXd(s.force_tangents.transpose()); },
          "(NF, 3) unit backbone tangent at each force location")
      .def_property_readonly(
          "sensor_points", [](const PcsState& s) { return Eigen::MatrixXd(s.sensor_points.transpose()); },
          "(NS, 3) sensor positions, m")
      .def_readonly("tip_position", &PcsState::tip, "(3,) tip position, m (alias of tip)")
      .def_readonly("tip", &PcsState::tip, "(3,) tip position, m (as ShapeResult.tip and Estimate.tip)")
      .def_readonly("converged", &PcsState::converged, "the force-point fixed point (Fig. 3) converged")
      .def_readonly("fixed_point_iterations", &PcsState::fixed_point_iterations,
                    "sweeps the force-point fixed point took (a Newton Jacobian counts 3)")
      .def_readonly("s", &PcsState::s, "(N,) arc length of the dense backbone, m (when recorded)")
      .def_property_readonly(
          "positions", [](const PcsState& s) { return Eigen::MatrixXd(s.position.transpose()); },
          "(N, 3) backbone samples (when recorded)")
      .def_readonly("rotations", &PcsState::rotation, "list of N (3, 3) Bishop frames R_base_bishop (when recorded)")
      .def(py::pickle(
          [](const PcsState& s) {
            return py::make_tuple(s.tau_L, Eigen::MatrixXd(s.force_points), Eigen::MatrixXd(s.sensor_points),
                                  Eigen::MatrixXd(s.sensor_frames), s.tip, s.fixed_point_iterations,
                                  s.fixed_point_change, s.converged, s.s, Eigen::MatrixXd(s.position), s.rotation,
                                  Eigen::MatrixXd(s.force_tangents));
          },
          [](const py::tuple& t) {
            if (t.size() != 12) throw InputError("PcsState: a pickled state has 12 values");
            PcsState s;
            s.tau_L = t[0].cast<Eigen::VectorXd>();
            s.force_points = t[1].cast<Eigen::MatrixXd>();
            s.sensor_points = t[2].cast<Eigen::MatrixXd>();
            s.sensor_frames = t[3].cast<Eigen::MatrixXd>();
            s.tip = t[4].cast<Eigen::Vector3d>();
            s.fixed_point_iterations = t[5].cast<int>();
            s.fixed_point_change = t[6].cast<double>();
            s.converged = t[7].cast<bool>();
            s.s = t[8].cast<Eigen::VectorXd>();
            s.position = t[9].cast<Eigen::MatrixXd>();
            s.rotation = t[10].cast<std::vector<Eigen::Matrix3d>>();
            s.force_tangents = t[11].cast<Eigen::MatrixXd>();
            return s;
          }))
      .def("__repr__", [](const PcsState& s) {
        return "PcsState(tip=" + detail::format_vector(s.tip) + ", tau_L=" + detail::format_vector(s.tau_L) +
               ", converged=" + (s.converged ? "True" : "False") + ")";
      });

  py::class_<PcsJacobians>(
      m, "PcsJacobians",
      "Total derivatives of paper eq. 15 through the force-point fixed point (forces stacked by force).")
      .def_readonly("J_tauF", &PcsJacobians::J_tauF, "(n, 3 NF) distal torsions w.r.t. forces, 1/(m N)")
      .def_readonly("J_tautau", &PcsJacobians::J_tautau, "(n, n) distal torsions w.r.t. proximal torsions tau0")
      .def_readonly("J_tauq", &PcsJacobians::J_tauq, "(n, 2n) distal torsions w.r.t. q = [alpha; beta]")
      .def_readonly("J_PF", &PcsJacobians::J_PF, "(3 NS, 3 NF) sensor positions w.r.t. forces, m/N")
      .def_readonly("J_Ptau", &PcsJacobians::J_Ptau, "(3 NS, n) sensor positions w.r.t. tau0, m^2")
      .def_readonly("J_Pq", &PcsJacobians::J_Pq, "(3 NS, 2n) sensor positions w.r.t. q")
      .def_readonly("Gamma", &PcsJacobians::Gamma, "(n, 3 NF) d chi/dP (I - d xi/dP)^-1 (paper eq. 15)")
      .def("__repr__", [](const PcsJacobians& j) {
        return "PcsJacobians(sensors=" + std::to_string(j.J_PF.rows() / 3) +
               ", forces=" + std::to_string(j.J_PF.cols() / 3) + ", tubes=" + std::to_string(j.J_tautau.rows()) + ")";
      });

  // Forces cross the boundary as (NF, 3) arrays; the core uses (3, NF) columns.
  py::class_<PcsModel>(m, "PcsModel", "PCS model with forces and sensors at fractions of beta_1.")
      .def(py::init([](Robot robot, std::vector<double> forces, std::vector<double> sensors, PcsOptions o,
                       const std::optional<Array>& offsets) {
             const long ns = static_cast<long>(sensors.size());
             Eigen::Matrix3Xd off = offsets ? points_from_rows(*offsets, "sensor_offsets", ns) : Eigen::Matrix3Xd();
             return PcsModel(std::move(robot), std::move(forces), std::move(sensors), o, std::move(off));
           }),
           "robot"_a, "force_fractions"_a, "sensor_fractions"_a, "options"_a = PcsOptions{},
           "sensor_offsets"_a = py::none(),
           "sensor_offsets: (NS, 3) tracked points off the backbone, innermost tube's material frame, m; "
           "None: on the backbone.")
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
          "actuation"_a, "forces"_a, "tau0"_a, "PcsJacobians at (actuation, forces (NF, 3) N, tau0 (n,) 1/m).")
      .def("pcc", &PcsModel::pcc, "actuation"_a, "record"_a = true,
           "The unloaded, torsionally rigid PCC shape at this actuation (record: keep the dense backbone).");

  m.def("pcs_shape", &pcs_shape, "robot"_a, "actuation"_a, "loads"_a, "options"_a = PcsOptions{},
        "PCS shape under point loads with the torsions solved (ShapeResult); ctrforce.shape() with model Pcs.");
  m.def("pcc_shape", &pcc_shape, "robot"_a, "actuation"_a, "loads"_a = Loads{}, "options"_a = PcsOptions{},
        "Unloaded PCC shape (ShapeResult); loads must be empty.");

  py::class_<ObserverGain>(m, "ObserverGain",
                           "Observer gain L = W^-1 C^T from a Lyapunov equation (the KPCS observer, paper eq. 18).")
      .def_readonly("L", &ObserverGain::L, "gain matrix")
      .def_readonly("W", &ObserverGain::W, "symmetric positive definite Lyapunov solution")
      .def_readonly("theta", &ObserverGain::theta, "decay rate used, 1/s")
      .def_readonly("lyapunov_residual", &ObserverGain::lyapunov_residual, "relative residual of the Lyapunov solve")
      .def("__repr__", [](const ObserverGain& g) {
        return "ObserverGain(theta=" + Robot::num(g.theta) + ", lyapunov_residual=" + Robot::num(g.lyapunov_residual) +
               ")";
      });
  m.def(
      "solve_lyapunov", [](const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) { return solve_lyapunov(A, Q).X; },
      "A"_a, "Q"_a, "X solving A^T X + X A = Q (Bartels-Stewart).");
  m.def("observer_gain", &observer_gain, "A"_a, "C"_a, "theta"_a,
        "Gain with Re eig(A - L C) <= -theta: W solves (A + theta I)^T W + W (A + theta I) = 2 C^T C, L = W^-1 C^T; "
        "raises InputError if theta <= -min Re eig(A) or (A, C) is not observable.");
}

}  // namespace ctrforce::python
