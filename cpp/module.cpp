// ctrforce._core: the Python extension. Translation only, no numerics (STYLE.md 5).
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/version.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "ctrforce core (C++): robot model, Cosserat and PCS models, KPCS observer";
  m.attr("__version__") = ctrforce::version();
  py::register_exception<ctrforce::InputError>(m, "InputError", PyExc_ValueError).attr("__doc__") =
      "Bad input (a file, a key, a shape or a value out of range); the message names it.";
  py::register_exception<ctrforce::ConvergenceError>(m, "ConvergenceError", PyExc_RuntimeError).attr("__doc__") =
      "A solver found no equilibrium; the message gives the sample or actuation and the residual.";
  ctrforce::python::bind_robot(m);
  ctrforce::python::bind_io(m);
  ctrforce::python::bind_cosserat(m);
  ctrforce::python::bind_pcs(m);
  ctrforce::python::bind_observer(m);
  ctrforce::python::bind_run(m);
  ctrforce::python::bind_estimator(m);
  ctrforce::python::bind_simulate(m);
  ctrforce::python::bind_shape(m);
  ctrforce::python::bind_testing(m);
  ctrforce::python::bind_metrics(m);
}
