// Shape checks at the binding boundary: numpy arrays are checked (dimensions, shape,
// finiteness) before anything is converted, so a wrong shape is an InputError naming the
// argument and both shapes, never an out-of-bounds read or write.
#pragma once

#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <Eigen/Core>

#include "ctrforce/core/errors.hpp"

namespace ctrforce::python {

using Array = pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>;

inline std::string shape_of(const Array& a) {
  std::string s = "(";
  for (pybind11::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// Points given as rows (K, 3), or one point as a flat (3,), to (3, K) columns. `expected` >= 0
/// also checks K. `allow_nan`: NaN marks a missing value (a tracker dropout); inf is an error.
inline Eigen::Matrix3Xd points_from_rows(const Array& a, const char* name, long expected = -1, bool allow_nan = false) {
  const bool flat = a.ndim() == 1 && a.shape(0) == 3;
  const bool rows = a.ndim() == 2 && a.shape(1) == 3;
  const long k = flat ? 1 : rows ? static_cast<long>(a.shape(0)) : -1;
  if (k < 0 || (expected >= 0 && k != expected)) {
    const std::string want = expected >= 0 ? "(" + std::to_string(expected) + ", 3)" : "(K, 3)";
    throw InputError(std::string(name) + ": expected an array of shape " + want +
                     (expected == 1 || expected < 0 ? " or (3,)" : "") + ", got " + shape_of(a));
  }
  Eigen::Matrix3Xd out(3, k);
  const double* d = a.data();
  for (long j = 0; j < k; ++j)
    for (int c = 0; c < 3; ++c) out(c, j) = d[3 * j + c];
  const bool bad = allow_nan ? (out.array().isInf()).any() : !out.allFinite();
  if (bad) throw InputError(std::string(name) + ": non-finite value");
  return out;
}

/// Quaternions given as rows (K, 4) qw, qx, qy, qz to (4, K) columns; K must be `expected`.
/// NaN marks a missing orientation; inf is an error.
inline Eigen::Matrix4Xd quaternions_from_rows(const Array& a, const char* name, long expected) {
  if (a.ndim() != 2 || a.shape(1) != 4 || static_cast<long>(a.shape(0)) != expected)
    throw InputError(std::string(name) + ": expected an array of shape (" + std::to_string(expected) +
                     ", 4) (qw, qx, qy, qz per sensor), got " + shape_of(a));
  Eigen::Matrix4Xd out(4, expected);
  const double* d = a.data();
  for (long j = 0; j < expected; ++j)
    for (int c = 0; c < 4; ++c) out(c, j) = d[4 * j + c];
  if ((out.array().isInf()).any()) throw InputError(std::string(name) + ": non-finite value");
  return out;
}

/// (N, K * width) row blocks (x_1, y_1, z_1, x_2, ..) as a numpy (N, K, width) array.
inline pybind11::array_t<double> row_blocks(const Eigen::MatrixXd& m, long width) {
  const long n = static_cast<long>(m.rows()), k = static_cast<long>(m.cols()) / width;
  pybind11::array_t<double> out({n, k, width});
  auto o = out.mutable_unchecked<3>();
  for (long i = 0; i < n; ++i)
    for (long j = 0; j < k; ++j)
      for (long c = 0; c < width; ++c) o(i, j, c) = m(i, j * width + c);
  return out;
}

}  // namespace ctrforce::python
