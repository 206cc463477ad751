#include <cmath>
#include <optional>

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bind_options.hpp"
#include "bindings.hpp"
#include "ctrforce/core/backbone.hpp"
#include "ctrforce/cosserat.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

namespace {
/// (N, 3) copy of a (3, N) column matrix: numpy users expect one row per sample.
Eigen::MatrixXd rows(const Eigen::Matrix3Xd& m) { return m.transpose(); }
}  // namespace

void bind_cosserat(py::module_& m) {
  py::enum_<CosseratIntegrator>(m, "CosseratIntegrator", "ODE method for the rod equations (both SUNDIALS).")
      .value("RungeKutta", CosseratIntegrator::RungeKutta, "ARKODE ERKStep, Dormand-Prince 5(4) (default)")
      .value("Adams", CosseratIntegrator::Adams, "CVODE Adams-Moulton");

  py::class_<CosseratOptions> cosseratoptions_cls(m, "CosseratOptions",
                                                  "Options of the exact Cosserat solver (see docs/options.md).");
  bind_option_fields<CosseratOptions>(cosseratoptions_cls);
  cosseratoptions_cls.def(py::init<>(), "The defaults (docs/options.md).")
      .def_readwrite("integrator", &CosseratOptions::integrator, "CosseratIntegrator: ODE method")
      .def("validate", &CosseratOptions::validate, "source"_a = "CosseratOptions",
           "Raise InputError naming source and the key.");

  py::class_<CosseratStability>(m, "CosseratStability",
                                "Elastic stability of an equilibrium (Jacobi test of the energy's second variation).")
      .def_readonly("computed", &CosseratStability::computed, "False if the check was off or the solve failed")
      .def_readonly("stable", &CosseratStability::stable, "margin above CosseratOptions.stability_threshold")
      .def_readonly("margin", &CosseratStability::margin,
                    "min of the Jacobi determinant D(s) (1 at the tip); <= 0: unstable")
      .def_readonly("margin_arc_length_m", &CosseratStability::margin_arc_length_m, "s where the minimum is, m")
      .def_readonly("base_determinant", &CosseratStability::base_determinant, "D at the actuators")
      .def_readonly("conjugate_points", &CosseratStability::conjugate_points, "sign changes of D: unstable modes")
      .def_readonly("carried", &CosseratStability::carried,
                    "the verdict (and margin) of the last tested equilibrium of this warm path "
                    "(CosseratOptions.stability_reuse)")
      .def("__repr__", [](const CosseratStability& s) {
        if (!s.computed) return std::string("CosseratStability(computed=False)");
        return std::string("CosseratStability(stable=") + (s.stable ? "True" : "False") +
               ", margin=" + Robot::num(s.margin) + ", conjugate_points=" + std::to_string(s.conjugate_points) +
               (s.carried ? ", carried=True)" : ")");
      });

  py::class_<CosseratResult>(m, "CosseratResult", "A solved backbone; arrays are copies.")
      .def("converged", &CosseratResult::converged, "True if the shooting residual met the tolerance")
      .def_readonly("message", &CosseratResult::message, "why the solve stopped (empty on success)")
      .def_readonly("iterations", &CosseratResult::iterations, "Newton iterations, all continuation steps included")
      .def_readonly("continuation_steps", &CosseratResult::continuation_steps,
                    "load continuation steps (0: the direct solve converged)")
      .def_readonly("jacobian_evaluations", &CosseratResult::jacobian_evaluations, "shooting Jacobians computed")
      .def_readonly("residual", &CosseratResult::residual, "final scaled shooting residual, 1/m")
      .def_readonly("s", &CosseratResult::s, "(N,) arc length, m")
      .def_property_readonly(
          "positions", [](const CosseratResult& r) { return rows(r.position); },
          "(N, 3) backbone positions, base frame, m")
      .def_property_readonly(
          "rotations", [](const CosseratResult& r) { return r.rotation; },
          "list of N (3, 3) Bishop frames R_base_bishop")
      .def_property_readonly(
          "torsion", [](const CosseratResult& r) { return Eigen::MatrixXd(r.torsion.transpose()); },
          "(N, n) u_iz, 1/m, NaN where tube i is absent")
      .def_property_readonly(
          "twist", [](const CosseratResult& r) { return Eigen::MatrixXd(r.twist.transpose()); },
          "(N, n) theta_i about the Bishop frame, rad, NaN where absent")
      .def_property_readonly(
          "moments", [](const CosseratResult& r) { return rows(r.moment_world); },
          "(N, 3) internal moment, base frame, N m")
      .def_property_readonly(
          "forces", [](const CosseratResult& r) { return rows(r.force_world); }, "(N, 3) internal force, base frame, N")
      .def_readonly("unknowns", &CosseratResult::unknowns, "shooting unknowns (warm start)")
      .def_readonly("energy", &CosseratResult::energy, "total potential energy, J (compares equilibria)")
      .def_readonly("stability", &CosseratResult::stability, "CosseratStability of this equilibrium")
      .def_property_readonly(
          "stable", [](const CosseratResult& r) { return r.stability.stable; }, "stability.stable")
      .def_property_readonly("tip_position", &CosseratResult::tip_position, "(3,) tip position, m (alias of tip)")
      .def_property_readonly("tip", &CosseratResult::tip_position, "(3,) tip position, m (as ShapeResult.tip)")
      .def_property_readonly("tip_rotation", &CosseratResult::tip_rotation,
                             "(3, 3) R_base_tip: the innermost tube's material frame at the tip")
      .def("__repr__", [](const CosseratResult& r) {
        return std::string("CosseratResult(converged=") + (r.converged() ? "True" : "False") +
               ", tip=" + detail::format_vector(r.tip_position()) + ", residual=" + Robot::num(r.residual) + ")";
      });

  py::class_<CosseratSolver>(m, "CosseratSolver",
                             "Exact Cosserat CTR solver (Rucker 2010). Not thread-safe: one per thread.")
      .def(py::init<Robot, CosseratOptions>(), "robot"_a, "options"_a = CosseratOptions{})
      .def_property_readonly("robot", &CosseratSolver::robot, "the Robot this solver was made for")
      .def_property_readonly("unknown_count", &CosseratSolver::unknown_count, "number of shooting unknowns (2 + n)")
      .def(
          "solve",
          [](CosseratSolver& s, const Actuation& q, const Loads& loads, const std::optional<Eigen::VectorXd>& guess) {
            return guess ? s.solve(q, loads, *guess) : s.solve(q, loads);
          },
          "actuation"_a, "loads"_a = Loads{}, "guess"_a = py::none(), py::call_guard<py::gil_scoped_release>(),
          "Solve; raises ConvergenceError with the residual if no equilibrium is found.")
      .def(
          "try_solve",
          [](CosseratSolver& s, const Actuation& q, const Loads& loads, const std::optional<Eigen::VectorXd>& guess) {
            return guess ? s.try_solve(q, loads, *guess) : s.try_solve(q, loads);
          },
          "actuation"_a, "loads"_a = Loads{}, "guess"_a = py::none(), py::call_guard<py::gil_scoped_release>(),
          "Solve without raising: check result.converged() and result.message.")
      .def(
          "equilibria",
          [](CosseratSolver& s, const Actuation& q, const Loads& loads) { return s.equilibria(q, loads); },
          "actuation"_a, "loads"_a = Loads{}, py::call_guard<py::gil_scoped_release>(),
          "Every distinct equilibrium the branch search finds, with energy and stability, lowest energy first.")
      .def("shooting_residual", &CosseratSolver::shooting_residual, "actuation"_a, "loads"_a, "unknowns"_a,
           py::call_guard<py::gil_scoped_release>(),
           "Scaled boundary residual at the tip (1/m) for the shooting unknowns (see CosseratResult.unknowns).")
      .def("__repr__", [](const CosseratSolver& s) {
        return "CosseratSolver(tubes=" + std::to_string(s.robot().tube_count()) + ")";
      });

  m.def(
      "tracked_points",
      [](const CosseratResult& r, double length, const std::vector<double>& fractions,
         const std::optional<Array>& offsets) {
        if (r.s.size() < 2 || r.rotation.size() != static_cast<std::size_t>(r.s.size()) || r.twist.rows() < 1)
          throw InputError("tracked_points: the result has no backbone (did it converge?)");
        if (!(length > 0) || !std::isfinite(length))
          throw InputError("tracked_points: length = " + Robot::num(length) + " must be positive (beta_1, m)");
        for (double f : fractions)
          if (!(f > 0 && f <= 1)) throw InputError("tracked_points: fraction " + Robot::num(f) + " must be in (0, 1]");
        const auto k = static_cast<long>(fractions.size());
        const Eigen::Matrix3Xd off = offsets ? points_from_rows(*offsets, "offsets", k) : Eigen::Matrix3Xd();
        const TrackedPoints t =
            tracked_points(r.s, r.position, r.rotation, r.twist.row(0).transpose(), length, fractions, off);
        py::array_t<double> frames({k, 3L, 3L});
        auto f = frames.mutable_unchecked<3>();
        for (long j = 0; j < k; ++j)
          for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) f(j, a, b) = t.frames[static_cast<std::size_t>(j)](a, b);
        return py::make_tuple(Eigen::MatrixXd(t.positions.transpose()), frames);
      },
      "result"_a, "length"_a, "fractions"_a, "offsets"_a = py::none(),
      "(positions (K, 3) m, frames (K, 3, 3)) of K tracked points on a Cosserat backbone: the backbone point at "
      "each fraction of `length` (beta_1, m) plus offsets[k] (m, in the innermost tube's material frame), and that "
      "frame. The one sensing model of the simulator, the sweep and the calibration.");
}

}  // namespace ctrforce::python
