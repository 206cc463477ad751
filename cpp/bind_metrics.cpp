// Bindings: ctrforce.metrics (simulation/metrics.hpp), one definition of each score. Arrays of
// (N, 3) rows; shapes are checked before anything is converted.
#include <optional>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bind_arrays.hpp"
#include "bindings.hpp"
#include "ctrforce/simulation/metrics.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace ctrforce::python {

namespace {

metrics::Rows rows(const Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(std::string(name) + ": expected an array of shape (N, 3), got " + shape_of(a));
  metrics::Rows out(a.shape(0), 3);
  auto v = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i)
    for (int c = 0; c < 3; ++c) out(i, c) = v(i, c);
  return out;
}

metrics::Mask mask_of(const std::optional<py::array_t<bool, py::array::c_style | py::array::forcecast>>& m) {
  if (!m) return {};
  if (m->ndim() != 1)
    throw InputError("mask: expected a boolean array of shape (N,), got " + std::to_string(m->ndim()) + " dimensions");
  metrics::Mask out(m->shape(0));
  for (py::ssize_t i = 0; i < m->shape(0); ++i) out(i) = m->data()[i];
  return out;
}

using OptMask = std::optional<py::array_t<bool, py::array::c_style | py::array::forcecast>>;

}  // namespace

void bind_metrics(py::module_& m) {
  py::module_ mm = m.def_submodule(
      "metrics",
      "How estimates are scored against the truth: one definition of each figure (the demo, the report, "
      "the tracking benchmark and the studies use these). Arrays are (N, 3), one row per sample; mask "
      "(N,) bool selects the samples scored (None: all).");
  mm.def(
      "tip_error",
      [](const Array& tip, const Array& true_tip, const Eigen::VectorXd& beta1) {
        return metrics::tip_error(rows(tip, "tip"), rows(true_tip, "true_tip"), beta1);
      },
      "tip"_a, "true_tip"_a, "beta1"_a,
      "J_e of each sample (N,): |tip - true_tip| / beta_1 (the paper's normalised tip error).");
  mm.def(
      "force_error_of_rms_force",
      [](const Array& f, const Array& t, const OptMask& mask) {
        return metrics::force_error_of_rms_force(rows(f, "force"), rows(t, "true_force"), mask_of(mask));
      },
      "force"_a, "true_force"_a, "mask"_a = py::none(),
      "Mean |F - F_true| over the scored samples relative to the RMS |F_true| over them: the error of a force that "
      "varies, vanishes or turns (a fraction; NaN without a true force).");
  mm.def(
      "mean_relative_force_error",
      [](const Array& f, const Array& t, const OptMask& mask) {
        return metrics::mean_relative_force_error(rows(f, "force"), rows(t, "true_force"), mask_of(mask));
      },
      "force"_a, "true_force"_a, "mask"_a = py::none(),
      "Mean over the scored samples of |F - F_true| / |F_true| (samples without a true force left out): the "
      "relative error of a force that does not vanish, e.g. a hung weight (a fraction).");
  mm.def(
      "mean_force_error",
      [](const Array& f, const Array& t, const OptMask& mask) {
        const metrics::MeanForceError e =
            metrics::mean_force_error(rows(f, "force"), rows(t, "true_force"), mask_of(mask));
        return py::make_tuple(e.magnitude, e.angle_deg);
      },
      "force"_a, "true_force"_a, "mask"_a = py::none(),
      "(magnitude, angle_deg): the mean force over the scored samples against the mean true force, the relative "
      "error of its magnitude and the angle between them (a constant force).");
  mm.def(
      "lateral_force_error",
      [](const Array& f, const Array& t, const Array& tangent, const OptMask& mask) {
        const metrics::LateralForceError e = metrics::lateral_force_error(rows(f, "force"), rows(t, "true_force"),
                                                                          rows(tangent, "tangent"), mask_of(mask));
        return py::make_tuple(e.of_force, e.of_lateral);
      },
      "force"_a, "true_force"_a, "tangent"_a, "mask"_a = py::none(),
      "(of_force, of_lateral): the mean part of F - F_true normal to `tangent` (a unit row per sample) relative to "
      "the RMS |F_true| and to the RMS lateral true force.");
  mm.def(
      "coverage",
      [](const Array& f, const Array& t, const Array& sd, const OptMask& mask) {
        return metrics::coverage(rows(f, "force"), rows(t, "true_force"), rows(sd, "force_std"), mask_of(mask));
      },
      "force"_a, "true_force"_a, "force_std"_a, "mask"_a = py::none(),
      "(3,) fraction of the scored samples whose 1-sigma band holds the truth, per component x, y, z.");
  mm.def(
      "settle_samples",
      [](const Array& f, const Array& t, long onset, double tolerance, long hold) {
        return metrics::settle_samples(rows(f, "force"), rows(t, "true_force"), onset, tolerance, hold);
      },
      "force"_a, "true_force"_a, "onset"_a, "tolerance"_a = 0.3, "hold"_a = 10,
      "Samples from `onset` until |F - F_true| stays within tolerance * |F_true(onset)| for `hold` samples.");
  mm.def(
      "left_after_release",
      [](const Array& f, const Array& t, long release, long after, long window) {
        return metrics::left_after_release(rows(f, "force"), rows(t, "true_force"), release, after, window);
      },
      "force"_a, "true_force"_a, "release"_a, "after"_a = 20, "window"_a = 10,
      "Mean |F| over samples [release + after, release + after + window) relative to |F_true| just before the "
      "release (a fraction): what the estimate keeps of a force that is gone.");
}

}  // namespace ctrforce::python
