#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "ctrforce/simulation/testing.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

void bind_testing(py::module_& m) {
  py::module_ t =
      m.def_submodule("testing", "The test kit: the paper's robot and path, Cosserat ground truth, references.");
  t.def("paper_table2_robot", &testing::paper_table2_robot, "The paper's Table 2 simulation robot.");
  t.def("paper_path", &testing::paper_path, "u"_a, "The paper's simulation path (sec. 5.2) at u in [0, 1].");
  py::class_<testing::TruthSample>(t, "TruthSample", "A tracker sample with its Cosserat ground truth.")
      .def_readonly("t", &testing::TruthSample::t, "s")
      .def_readonly("q", &testing::TruthSample::q, "(2n,) actuation [alpha; beta]")
      .def_property_readonly(
          "measured", [](const testing::TruthSample& s) { return Eigen::MatrixXd(s.measured.transpose()); },
          "(NS, 3) sensor positions with noise, m")
      .def_readonly("truth", &testing::TruthSample::truth, "the Cosserat solution (CosseratResult)");
  t.def("truth_along", &testing::truth_along, "robot"_a, "path"_a, "samples"_a, "dt"_a, "loads"_a, "sensors"_a,
        "noise_rms_3d"_a = 0.0, "seed"_a = 1u, "options"_a = CosseratOptions{},
        "Cosserat truth along path(u), u = k / (samples - 1): loads(q, t) -> Loads per sample, sensors at fractions of "
        "beta_1, Gaussian noise of noise_rms_3d (m, RMS of the 3-D error), warm-started along the path.");
  t.def("circular_arc", &testing::circular_arc, "kappa"_a, "alpha"_a, "s"_a,
        "Unloaded one-tube shape at arc length s (bends toward +x at alpha = 0).");
  t.def("elastica_tip", &testing::elastica_tip, "alpha"_a,
        "Cantilever elastica tip (deflection, axial) / L for alpha = P L^2 / EI.");
  t.def("mean_shape_error", &testing::mean_shape_error, "s1"_a, "p1"_a, "s2"_a, "p2"_a, "length"_a,
        "Mean distance between two backbones (s (N,), positions (3, N)) over [0, length], m.");
}

}  // namespace ctrforce::python
