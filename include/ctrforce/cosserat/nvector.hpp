// ctrforce — SUNDIALS serial N_Vector with its arithmetic compiled in this project.
//
// Why: Debian 12's libsundials (6.4.1+dfsg1-3) ships its vector kernels unoptimised (they read
// every operand from the stack, -O0 style), and for a 20-130 state rod ODE those kernels are
// most of the integration time. SUNDIALS dispatches every vector operation through the
// vector's ops table, and clones copy that table, so replacing the arithmetic entries of one
// serial vector moves all of the integrator's vector work into code built with our flags.
// Storage, cloning and destruction stay SUNDIALS' own (N_VNew_Serial).
#pragma once

#include <algorithm>
#include <cmath>

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

// The hottest kernels in an AVX2 clone too, picked at load time where the CPU has it (GCC on
// x86-64 Linux: an ifunc). The arithmetic per element is the same, so are the results, to the bit.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define CTRFORCE_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CTRFORCE_VECTOR_CLONES
#endif

namespace ctrforce::detail::nvec {

inline sunindextype len(N_Vector v) { return NV_LENGTH_S(v); }
inline double* d(N_Vector v) { return NV_DATA_S(v); }

CTRFORCE_VECTOR_CLONES inline void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  const double *xs = d(x), *ys = d(y);
  double* zs = d(z);
  for (sunindextype i = 0, n = len(x); i < n; ++i) zs[i] = a * xs[i] + b * ys[i];
}
inline void constant(double c, N_Vector z) { std::fill(d(z), d(z) + len(z), c); }
inline void prod(N_Vector x, N_Vector y, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = d(x)[i] * d(y)[i];
}
inline void div(N_Vector x, N_Vector y, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = d(x)[i] / d(y)[i];
}
CTRFORCE_VECTOR_CLONES inline void scale(double c, N_Vector x, N_Vector z) {
  const double* xs = d(x);
  double* zs = d(z);
  for (sunindextype i = 0, n = len(x); i < n; ++i) zs[i] = c * xs[i];
}
inline void abs(N_Vector x, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = std::abs(d(x)[i]);
}
inline void inv(N_Vector x, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = 1.0 / d(x)[i];
}
inline void add_const(N_Vector x, double b, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = d(x)[i] + b;
}
inline double dot(N_Vector x, N_Vector y) {
  double s = 0.0;
  for (sunindextype i = 0, n = len(x); i < n; ++i) s += d(x)[i] * d(y)[i];
  return s;
}
inline double max_norm(N_Vector x) {
  double m = 0.0;
  for (sunindextype i = 0, n = len(x); i < n; ++i) m = std::max(m, std::abs(d(x)[i]));
  return m;
}
inline double wsqr_sum(N_Vector x, N_Vector w) {
  const double *xs = d(x), *ws = d(w);
  double s = 0.0;
  for (sunindextype i = 0, n = len(x); i < n; ++i) {
    const double p = xs[i] * ws[i];
    s += p * p;
  }
  return s;
}
inline double wsqr_sum_mask(N_Vector x, N_Vector w, N_Vector id) {
  double s = 0.0;
  for (sunindextype i = 0, n = len(x); i < n; ++i)
    if (d(id)[i] > 0.0) {
      const double p = d(x)[i] * d(w)[i];
      s += p * p;
    }
  return s;
}
inline double wrms_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqr_sum(x, w) / static_cast<double>(len(x))); }
inline double wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  return std::sqrt(wsqr_sum_mask(x, w, id) / static_cast<double>(len(x)));
}
inline double min(N_Vector x) {
  double m = d(x)[0];
  for (sunindextype i = 1, n = len(x); i < n; ++i) m = std::min(m, d(x)[i]);
  return m;
}
inline double wl2_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqr_sum(x, w)); }
inline double l1_norm(N_Vector x) {
  double s = 0.0;
  for (sunindextype i = 0, n = len(x); i < n; ++i) s += std::abs(d(x)[i]);
  return s;
}
inline void compare(double c, N_Vector x, N_Vector z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) d(z)[i] = std::abs(d(x)[i]) >= c ? 1.0 : 0.0;
}
inline sunbooleantype inv_test(N_Vector x, N_Vector z) {
  bool ok = true;
  for (sunindextype i = 0, n = len(x); i < n; ++i) {
    if (d(x)[i] == 0.0)
      ok = false;
    else
      d(z)[i] = 1.0 / d(x)[i];
  }
  return ok ? SUNTRUE : SUNFALSE;
}
inline double min_quotient(N_Vector num, N_Vector den) {
  double m = BIG_REAL;
  for (sunindextype i = 0, n = len(num); i < n; ++i)
    if (d(den)[i] != 0.0) m = std::min(m, d(num)[i] / d(den)[i]);
  return m;
}
// z may alias any X[k] (SUNDIALS allows it): column sweeps when z is at most X[0], else an
// element-by-element sweep.
// z = sum_k c_k X_k in one pass over z: every element reads its operands and is written once.
// This is the integrators' hottest kernel (an explicit Runge-Kutta step combines up to eight
// stacked vectors per stage and per solution); one pass per operand instead reads and writes z
// eight times (cold solves: 40 % of all instructions). The operand count is a template
// argument so that the sum over k unrolls and the loop over i vectorises. z may be one of the
// X_k (SUNDIALS passes the same vector, never an overlapping one): element i is read before it
// is written and no iteration touches another's element, which is what `ivdep` promises.
template <int NV>
__attribute__((always_inline)) inline void combine(const double* c, const double* const* x, double* z, sunindextype n) {
#pragma GCC ivdep
  for (sunindextype i = 0; i < n; ++i) {
    double s = c[0] * x[0][i];
    for (int k = 1; k < NV; ++k) s += c[k] * x[k][i];
    z[i] = s;
  }
}
CTRFORCE_VECTOR_CLONES inline int linear_combination(int nv, double* c, N_Vector* X, N_Vector z) {
  constexpr int kUnrolled = 8;
  const sunindextype n = len(z);
  double* zs = d(z);
  if (nv >= 1 && nv <= kUnrolled) {
    const double* x[kUnrolled];
    for (int k = 0; k < nv; ++k) x[k] = d(X[k]);
    switch (nv) {
      case 1: combine<1>(c, x, zs, n); break;
      case 2: combine<2>(c, x, zs, n); break;
      case 3: combine<3>(c, x, zs, n); break;
      case 4: combine<4>(c, x, zs, n); break;
      case 5: combine<5>(c, x, zs, n); break;
      case 6: combine<6>(c, x, zs, n); break;
      case 7: combine<7>(c, x, zs, n); break;
      default: combine<8>(c, x, zs, n); break;
    }
    return 0;
  }
  for (sunindextype i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = 0; k < nv; ++k) s += c[k] * d(X[k])[i];
    zs[i] = s;
  }
  return 0;
}
CTRFORCE_VECTOR_CLONES inline int scale_add_multi(int nv, double* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  for (sunindextype i = 0, n = len(x); i < n; ++i) {
    const double xi = d(x)[i];
    for (int k = 0; k < nv; ++k) d(Z[k])[i] = a[k] * xi + d(Y[k])[i];
  }
  return 0;
}

/// A serial N_Vector of `size` entries whose arithmetic runs in this project's code.
inline N_Vector make(sunindextype size, SUNContext ctx) {
  N_Vector v = N_VNew_Serial(size, ctx);
  if (!v) return v;
  N_Vector_Ops o = v->ops;
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = abs;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = dot;
  o->nvmaxnorm = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = min;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = l1_norm;
  o->nvcompare = compare;
  o->nvinvtest = inv_test;
  o->nvminquotient = min_quotient;
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodlocal = dot;
  o->nvmaxnormlocal = max_norm;
  o->nvminlocal = min;
  o->nvl1normlocal = l1_norm;
  o->nvinvtestlocal = inv_test;
  o->nvminquotientlocal = min_quotient;
  o->nvwsqrsumlocal = wsqr_sum;
  o->nvwsqrsummasklocal = wsqr_sum_mask;
  // Vector-array ops are unused by ERKStep and CVODE (no sensitivities): keep none, so a
  // caller falls back to the fused ops above.
  o->nvdotprodmulti = nullptr;
  o->nvlinearsumvectorarray = nullptr;
  o->nvscalevectorarray = nullptr;
  o->nvconstvectorarray = nullptr;
  o->nvwrmsnormvectorarray = nullptr;
  o->nvwrmsnormmaskvectorarray = nullptr;
  o->nvscaleaddmultivectorarray = nullptr;
  o->nvlinearcombinationvectorarray = nullptr;
  return v;
}

}  // namespace ctrforce::detail::nvec
