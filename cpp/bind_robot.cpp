#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "bind_arrays.hpp"
#include "bindings.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/core/tracker_frame.hpp"
#include "ctrforce/io.hpp"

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
      .def_readwrite("outer_diameter", &Tube::outer_diameter, "outer diameter, m")
      .def_readwrite("inner_diameter", &Tube::inner_diameter, "inner diameter, m (0 for a rod)")
      .def_readwrite("straight_length", &Tube::straight_length, "proximal straight part, m")
      .def_readwrite("curved_length", &Tube::curved_length, "distal precurved part, m")
      .def_readwrite("youngs_modulus", &Tube::youngs_modulus, "Young's modulus E, Pa")
      .def_readwrite("shear_modulus", &Tube::shear_modulus, "shear modulus G, Pa")
      .def_readwrite("precurvature", &Tube::precurvature,
                     "curvature of the curved part, 1/m (bends toward the tube's x)")
      .def_property_readonly("length", &Tube::length, "straight_length + curved_length, m")
      .def_property_readonly("bending_stiffness", &Tube::bending_stiffness, "E I, N m^2")
      .def_property_readonly("torsional_stiffness", &Tube::torsional_stiffness, "G J, N m^2")
      .def(py::pickle(
          [](const Tube& t) {
            return py::make_tuple(t.outer_diameter, t.inner_diameter, t.straight_length, t.curved_length,
                                  t.youngs_modulus, t.shear_modulus, t.precurvature);
          },
          [](const py::tuple& s) {
            if (s.size() != 7) throw InputError("Tube: a pickled tube has 7 values, got " + std::to_string(s.size()));
            Tube t;
            t.outer_diameter = s[0].cast<double>();
            t.inner_diameter = s[1].cast<double>();
            t.straight_length = s[2].cast<double>();
            t.curved_length = s[3].cast<double>();
            t.youngs_modulus = s[4].cast<double>();
            t.shear_modulus = s[5].cast<double>();
            t.precurvature = s[6].cast<double>();
            return t;
          }))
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
      .def_readwrite("name", &Robot::name, "robot name (the TOML file's name key)")
      .def_readwrite("tubes", &Robot::tubes, "list of Tube, innermost first")
      .def_readwrite("sensor_fractions", &Robot::sensor_fractions,
                     "tracked points as fractions of beta_1 (0 base, 1 tip)")
      .def_property_readonly("tube_count", &Robot::tube_count, "number of tubes n")
      .def("validate", &Robot::validate, "source"_a = "robot",
           "Raise InputError (naming source, the tube and the key) if a value is outside its physical range.")
      // Pickled as its robot file (every digit kept): the same validation on the way back.
      .def(py::pickle([](const Robot& r) { return format_robot_toml(r); },
                      [](const std::string& text) { return parse_robot_toml(text, "<pickled robot>"); }))
      .def("__repr__", [](const Robot& r) {
        return "Robot(name=\"" + r.name + "\", tubes=" + std::to_string(r.tube_count()) +
               ", sensors=" + std::to_string(r.sensor_fractions.size()) + ")";
      });

  // A path is a str or any os.PathLike (pathlib.Path), as Python users expect.
  m.def(
      "load_robot", [](const std::filesystem::path& path) { return load_robot(path.string()); }, "path"_a,
      "Load and validate a robot TOML file (docs: File formats, Robot file).");
  m.def("parse_robot_toml", &parse_robot_toml, "text"_a, "source"_a = "<string>",
        "Parse and validate a robot from TOML text; errors name source.");

  py::class_<Actuation>(m, "Actuation", "alpha (n,) rad, beta (n,) m exterior lengths, innermost first.")
      .def(py::init<Eigen::VectorXd, Eigen::VectorXd>(), "alpha"_a, "beta"_a)
      .def(py::pickle([](const Actuation& q) { return py::make_tuple(q.alpha, q.beta); },
                      [](const py::tuple& s) {
                        if (s.size() != 2) throw InputError("Actuation: a pickled actuation is (alpha, beta)");
                        return Actuation(s[0].cast<Eigen::VectorXd>(), s[1].cast<Eigen::VectorXd>());
                      }))
      .def_readwrite("alpha", &Actuation::alpha, "(n,) tube base rotations, rad, innermost first")
      .def_readwrite("beta", &Actuation::beta, "(n,) exterior tube lengths, m (beta_1 >= beta_2 >= ... > 0)")
      .def_property_readonly("q", &Actuation::q, "(2n,) [alpha; beta]")
      .def_static("from_q", &Actuation::from_q, "q"_a, "tube_count"_a = -1,
                  "Split q = [alpha; beta] (2n,); tube_count >= 0 also checks the length.")
      .def("validate", &Actuation::validate, "robot"_a, "source"_a = "actuation",
           "Raise InputError if the actuation does not fit the robot (sizes, order, lengths).")
      .def("__repr__", [](const Actuation& a) {
        return "Actuation(alpha=" + detail::format_vector(a.alpha) + ", beta=" + detail::format_vector(a.beta) + ")";
      });

  m.def("transition_points", &transition_points, "robot"_a, "actuation"_a,
        "Sorted transition points in [0, beta_1] (m).");

  py::class_<Loads>(m, "Loads", "Point and uniform distributed forces, base frame.")
      .def(py::init<>(), "No loads; add them with add_point_force and add_distributed_force.")
      .def_static(
          "tip", [](const Eigen::Vector3d& f, const Actuation& q) { return Loads::tip(f, q.robot_length()); },
          "force"_a, "actuation"_a, "One force (3,) N, base frame, at the tip of the robot at this actuation (beta_1).")
      .def_static("tip", &Loads::tip, "force"_a, "robot_length"_a,
                  "One force (3,) N at arc length robot_length (m). It is at the tip only if robot_length equals "
                  "the actuation's beta_1; prefer Loads.tip(force, actuation).")
      .def(
          "add_point_force",
          [](Loads& l, double s, const Eigen::Vector3d& f) -> Loads& {
            l.point_forces.push_back({s, f});
            return l;
          },
          "s"_a, "force"_a, py::return_value_policy::reference_internal,
          "Add a point force (3,) N, base frame, at arc length s (m, 0 at the base); returns self.")
      .def(
          "add_distributed_force",
          [](Loads& l, double s0, double s1, const Eigen::Vector3d& w) -> Loads& {
            l.distributed_forces.push_back({s0, s1, w});
            return l;
          },
          "s_begin"_a, "s_end"_a, "force_per_length"_a, py::return_value_policy::reference_internal,
          "Add a uniform distributed force (3,) N/m, base frame, on s in [s_begin, s_end] (m); returns self.")
      .def("internal_force", &Loads::internal_force, "s"_a, "Internal force n(s) (N): all loads distal to s.")
      .def("scaled", &Loads::scaled, "factor"_a, "A copy with every load multiplied by factor.")
      .def_property_readonly(
          "point_forces",
          [](const Loads& l) {
            py::list out;
            for (const auto& f : l.point_forces) out.append(py::make_tuple(f.s, f.force_world));
            return out;
          },
          "list of (s, force): arc length (m) and force (3,) N, base frame")
      .def_property_readonly(
          "distributed_forces",
          [](const Loads& l) {
            py::list out;
            for (const auto& f : l.distributed_forces)
              out.append(py::make_tuple(f.s_begin, f.s_end, f.force_per_length_world));
            return out;
          },
          "list of (s_begin, s_end, force_per_length): m, m, (3,) N/m, base frame")
      .def("validate", &Loads::validate, "robot_length"_a, "source"_a = "loads",
           "Raise InputError if a load is not finite or lies outside [0, robot_length].")
      .def("__repr__", [](const Loads& l) {
        return "Loads(point_forces=" + std::to_string(l.point_forces.size()) +
               ", distributed_forces=" + std::to_string(l.distributed_forces.size()) + ")";
      });

  auto rows_of = [](const Eigen::Matrix3Xd& m) { return Eigen::MatrixXd(m.transpose()); };
  py::class_<TrackerFrame>(m, "TrackerFrame",
                           "The tracker front end: p_base = metres_per_unit * (rotation @ p_log + translation); "
                           "sensor offsets (innermost tube's material frame, m); encoder zeros (model = log + "
                           "offset). The default is the identity (base frame, m).")
      .def(py::init([](const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const std::string& units,
                       const std::optional<Array>& offsets, const Eigen::VectorXd& alpha, const Eigen::VectorXd& beta) {
             TrackerFrame f;
             f.rotation = R;
             f.translation = t;
             f.units = units;
             f.metres_per_unit = TrackerFrame::metres_per(units, "TrackerFrame");
             if (offsets) f.sensor_offsets_m = points_from_rows(*offsets, "sensor_offsets_m");
             f.alpha_offset_rad = alpha;
             f.beta_offset_m = beta;
             f.validate("TrackerFrame");
             return f;
           }),
           "rotation"_a = Eigen::Matrix3d::Identity(), "translation"_a = Eigen::Vector3d::Zero(), "units"_a = "m",
           "sensor_offsets_m"_a = py::none(), "alpha_offset_rad"_a = Eigen::VectorXd(),
           "beta_offset_m"_a = Eigen::VectorXd(),
           "rotation (3, 3) base from tracker; translation (3,) in the log's units; units \"m\" or \"mm\"; "
           "sensor_offsets_m (NS, 3); alpha_offset_rad, beta_offset_m (n,) or empty.")
      .def_readonly("rotation", &TrackerFrame::rotation, "(3, 3) R, base from tracker")
      .def_readonly("translation", &TrackerFrame::translation, "(3,) t, in the log's units")
      .def_readonly("units", &TrackerFrame::units, "unit of the log's positions: \"m\" or \"mm\"")
      .def_readonly("metres_per_unit", &TrackerFrame::metres_per_unit, "1 for m, 1e-3 for mm")
      .def_property_readonly(
          "sensor_offsets_m", [rows_of](const TrackerFrame& f) { return rows_of(f.sensor_offsets_m); },
          "(NS, 3) tracked point relative to its backbone point, innermost tube's material frame, m (0 rows: none)")
      .def_readonly("alpha_offset_rad", &TrackerFrame::alpha_offset_rad, "(n,) encoder zeros added to alpha_i, rad")
      .def_readonly("beta_offset_m", &TrackerFrame::beta_offset_m, "(n,) encoder zeros added to beta_i, m")
      .def(
          "positions_to_base",
          [rows_of](const TrackerFrame& f, const Array& p) {
            return rows_of(f.positions_to_base(points_from_rows(p, "positions", -1, true)));
          },
          "positions"_a, "(K, 3) log positions (log units, tracker frame) -> base frame, m; NaN stays NaN.")
      .def(
          "positions_to_log",
          [rows_of](const TrackerFrame& f, const Array& p) {
            return rows_of(f.positions_to_log(points_from_rows(p, "positions", -1, true)));
          },
          "positions"_a, "(K, 3) base frame, m -> what the tracker writes (log units, tracker frame).")
      .def(
          "orientations_to_base",
          [](const TrackerFrame& f, const Array& q) {
            const long k = q.ndim() == 2 ? static_cast<long>(q.shape(0)) : -1;
            return Eigen::MatrixXd(f.orientations_to_base(quaternions_from_rows(q, "orientations", k)).transpose());
          },
          "orientations"_a, "(K, 4) quaternions qw, qx, qy, qz sensor-to-tracker -> sensor-to-base.")
      .def("actuation_to_model", &TrackerFrame::actuation_to_model, "actuation"_a, "Log actuation + encoder zeros.")
      .def("actuation_to_log", &TrackerFrame::actuation_to_log, "actuation"_a, "Model actuation - encoder zeros.")
      .def("validate", &TrackerFrame::validate, "where"_a = "TrackerFrame",
           "Raise InputError unless rotation is a rotation and every entry is finite.")
      .def("__repr__", [](const TrackerFrame& f) {
        const Eigen::Quaterniond q(f.rotation);
        return "TrackerFrame(units=\"" + f.units +
               "\", quaternion=" + detail::format_vector(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z())) +
               ", translation=" + detail::format_vector(f.translation) +
               ", sensors=" + std::to_string(f.sensor_offsets_m.cols()) + ")";
      });
  m.def(
      "load_tracker", [](const std::filesystem::path& path) { return load_tracker(path.string()); }, "path"_a,
      "Load and validate a tracker file (docs: File formats, Tracker file).");
  m.def("parse_tracker_toml", &parse_tracker_toml, "text"_a, "source"_a = "<string>",
        "Parse and validate a tracker file from TOML text; errors name source and the key.");
  m.def("format_tracker_toml", &format_tracker_toml, "frame"_a, "header"_a = "",
        "The tracker file for a TrackerFrame (round-trip exact); header lines become comments.");
  m.def("format_robot_toml", &format_robot_toml, "robot"_a, "header"_a = "",
        "The robot file for a Robot (round-trip exact); header lines become comments.");
  // The command-line lists of the Python commands parse as the C++ commands' do.
  m.def("_parse_locations", &parse_locations, "spec"_a, "what"_a,
        "Locations as fractions of beta_1: 'tip', N (k/N) or 'f1,f2,..'; InputError naming `what`.");
  m.def(
      "_parse_force_locations",
      [](const std::string& spec, const std::string& what) {
        const ForceLocationSpec f = parse_force_locations(spec, what);
        return py::make_tuple(f.fractions, f.located, f.line, f.patch);
      },
      "spec"_a, "what"_a,
      "--forces: (fractions, located, line, patch): 'tip', N, 'f1,f2,..', 'free' / 'free:K' (K contacts whose "
      "arc lengths are estimated, located = True), 'line' / 'line:K' (a distributed load in `line` basis "
      "functions, fractions empty) or 'patch' (one uniform patch at an unknown place); InputError naming `what`.");
  m.def("_parse_number_list", &parse_number_list, "text"_a, "what"_a, "expected"_a = -1,
        "Comma-separated finite numbers; InputError naming `what` (and the count when expected >= 0).");
}

}  // namespace ctrforce::python
