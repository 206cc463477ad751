// Declarations shared by the binding translation units (one per concept).
#pragma once
#include <pybind11/pybind11.h>

namespace ctrforce::python {
void bind_robot(pybind11::module_& m);
void bind_io(pybind11::module_& m);  // after bind_robot
void bind_cosserat(pybind11::module_& m);
void bind_pcs(pybind11::module_& m);
void bind_observer(pybind11::module_& m);
void bind_run(pybind11::module_& m);        // after bind_observer: uses its types
void bind_estimator(pybind11::module_& m);  // after bind_run
void bind_simulate(pybind11::module_& m);
void bind_shape(pybind11::module_& m);
void bind_testing(pybind11::module_& m);
void bind_metrics(pybind11::module_& m);
}  // namespace ctrforce::python
