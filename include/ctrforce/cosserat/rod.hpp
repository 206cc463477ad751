// ctrforce — the rod equations of a loaded CTR (Rucker, Jones & Webster 2010) in a Bishop
// frame: the state layout and the right-hand side (see cosserat.hpp for the formulation).
#pragma once

#include <cmath>

#include <Eigen/Core>

#include <nvector/nvector_serial.h>
#include <sundials/sundials_nvector.h>

namespace ctrforce::detail {

/// Index map of the ODE state of one backbone copy (no magic offsets in the math).
struct CosseratLayout {
  int n = 0;
  static constexpr int p = 0, R = 3, m = 12, theta = 15;
  int uz() const { return theta + n; }
  int size() const { return theta + 2 * n; }
};

/// Index map of one linearised variation of a copy (a Jacobi field): the rotation dphi of the
/// frame in its own axes (dR = R [dphi]x), dm, dtheta and duz. Position variations are left
/// out: nothing the stability test or the boundary residual reads depends on them.
struct VariationLayout {
  int n = 0;
  static constexpr int phi = 0, m = 3, theta = 6;
  int uz() const { return theta + n; }
  int size() const { return theta + 2 * n; }
};

/// Per-section constants used by the right-hand side.
struct SectionData {
  int tube_count = 0;
  Eigen::VectorXd kappa;  // precurvature per tube, 1/m
  double sum_EI = 0.0;
  Eigen::Vector3d n_mid = Eigen::Vector3d::Zero();  // internal force at the section midpoint
  Eigen::Vector3d w = Eigen::Vector3d::Zero();      // distributed force per length on the section
  double s_mid = 0.0;
};

struct RhsData {
  CosseratLayout layout;
  int copies = 1;
  const SectionData* section = nullptr;
  Eigen::VectorXd EI, EI_over_GJ;
  /// With variations > 0 the state is one nominal copy followed by that many linearised
  /// variations of it (VariationLayout), and `copies` is ignored.
  int variations = 0;
  /// Integrate from the tip toward the base: the integrator's variable is t = s_flip - s.
  bool reverse = false;
  double s_flip = 0.0;
};

/// Right-hand side of one copy: reads like Rucker 2010 (see the file header). `at_nominal`
/// sees the frame, moment, Bishop curvature and the tubes' sines and cosines before the
/// last loop overwrites them (rod_rhs_with_variations linearises about them).
template <typename AtNominal>
inline void rod_rhs_impl(const RhsData& d, double s, const double* y, double* dy, AtNominal&& at_nominal) {
  const CosseratLayout& L = d.layout;
  const SectionData& sec = *d.section;
  Eigen::Map<const Eigen::Matrix3d> R(y + L.R);
  Eigen::Map<const Eigen::Vector3d> m(y + L.m);
  const double* theta = y + L.theta;
  const double* uz = y + L.uz();

  const Eigen::Vector3d mB = R.transpose() * m;
  double ux = mB.x(), uy = mB.y();
  // Each tube's sine and cosine once, kept in its output slots until the second loop (they
  // were a fifth of a solve computed twice); a straight tube here needs neither.
  double* sin_theta = dy + L.theta;
  double* cos_theta = dy + L.uz();
  for (int i = 0; i < sec.tube_count; ++i) {
    const double k = d.EI(i) * sec.kappa(i);
    double sn = 0.0, cs = 0.0;
    if (sec.kappa(i) != 0.0) {  // one sincos
      sn = std::sin(theta[i]);
      cs = std::cos(theta[i]);
    }
    sin_theta[i] = sn;
    cos_theta[i] = cs;
    ux -= k * sin_theta[i];
    uy += k * cos_theta[i];
  }
  ux /= sec.sum_EI;
  uy /= sec.sum_EI;

  const Eigen::Vector3d n = sec.n_mid + (sec.s_mid - s) * sec.w;
  const Eigen::Vector3d e3 = R.col(2);
  Eigen::Map<Eigen::Vector3d>(dy + L.p) = e3;
  Eigen::Map<Eigen::Matrix3d> dR(dy + L.R);
  dR.col(0) = -uy * e3;
  dR.col(1) = ux * e3;
  dR.col(2) = uy * R.col(0) - ux * R.col(1);
  Eigen::Map<Eigen::Vector3d>(dy + L.m) = -e3.cross(n);
  at_nominal(R, mB, ux, uy, n, sin_theta, cos_theta);
  for (int i = 0; i < L.n; ++i) {
    if (i < sec.tube_count) {
      const double uix = cos_theta[i] * ux + sin_theta[i] * uy;
      dy[L.theta + i] = uz[i];
      dy[L.uz() + i] = d.EI_over_GJ(i) * sec.kappa(i) * uix;
    } else {
      dy[L.theta + i] = 0.0;
      dy[L.uz() + i] = 0.0;
    }
  }
}

inline void rod_rhs(const RhsData& d, double s, const double* y, double* dy) {
  rod_rhs_impl(d, s, y, dy, [](auto&&...) {});
}

/// The nominal copy y and the derivatives of d.variations linearised variations v of it (the
/// Jacobi equations of the rod: dy's exact directional derivatives, no difference quotients).
inline void rod_rhs_with_variations(const RhsData& d, double s, const double* y, double* dy, const double* v,
                                    double* dv) {
  const VariationLayout V{d.layout.n};
  const int vdim = V.size();
  auto linearise = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& mB, double ux, double uy,
                       const Eigen::Vector3d& n, const double* sn, const double* cs) {
    // Scalar code: the fields are a fifth of a cold solve, and Eigen's small fixed-size maps
    // cost three times the arithmetic here.
    const SectionData& sec = *d.section;
    const Eigen::Vector3d a = R.col(1).cross(n), b = R.col(0).cross(n);  // dm' = phi_x a - phi_y b
    const double inv_EI = 1.0 / sec.sum_EI;
    const double r00 = R(0, 0), r10 = R(1, 0), r20 = R(2, 0), r01 = R(0, 1), r11 = R(1, 1), r21 = R(2, 1);
    for (int c = 0; c < d.variations; ++c) {
      const double* vc = v + c * vdim;
      double* dc = dv + c * vdim;
      const double px = vc[V.phi], py = vc[V.phi + 1], pz = vc[V.phi + 2];
      const double mx = vc[V.m], my = vc[V.m + 1], mz = vc[V.m + 2];
      // (R^T dm + mB x phi)_xy, less the tubes' precurvature terms, over sum EI
      double dux = r00 * mx + r10 * my + r20 * mz + mB.y() * pz - mB.z() * py;
      double duy = r01 * mx + r11 * my + r21 * mz + mB.z() * px - mB.x() * pz;
      for (int i = 0; i < sec.tube_count; ++i) {
        const double k = d.EI(i) * sec.kappa(i) * vc[V.theta + i];
        dux -= k * cs[i];
        duy -= k * sn[i];
      }
      dux *= inv_EI;
      duy *= inv_EI;
      dc[V.phi] = dux - uy * pz;  // du - u x phi
      dc[V.phi + 1] = duy + ux * pz;
      dc[V.phi + 2] = uy * px - ux * py;
      for (int k = 0; k < 3; ++k) dc[V.m + k] = px * a(k) - py * b(k);  // -(R (phi x e3)) x n
      for (int i = 0; i < V.n; ++i) {
        if (i < sec.tube_count) {
          const double dtheta = vc[V.theta + i];
          const double duix = cs[i] * dux + sn[i] * duy + (cs[i] * uy - sn[i] * ux) * dtheta;
          dc[V.theta + i] = vc[V.uz() + i];
          dc[V.uz() + i] = d.EI_over_GJ(i) * sec.kappa(i) * duix;
        } else {
          dc[V.theta + i] = 0.0;
          dc[V.uz() + i] = 0.0;
        }
      }
    }
  };
  rod_rhs_impl(d, s, y, dy, linearise);
}

inline int sundials_rhs(sunrealtype s, N_Vector y, N_Vector ydot, void* user) {
  const auto& d = *static_cast<const RhsData*>(user);
  const double* yy = NV_DATA_S(y);  // serial vectors (nvec::make): no call into the library
  double* dd = NV_DATA_S(ydot);
  const int dim = d.layout.size();
  if (d.variations > 0) {
    const double s_rod = d.reverse ? d.s_flip - s : s;
    rod_rhs_with_variations(d, s_rod, yy, dd, yy + dim, dd + dim);
    if (d.reverse)
      for (int i = 0, size = dim + d.variations * VariationLayout{d.layout.n}.size(); i < size; ++i) dd[i] = -dd[i];
    return 0;
  }
  if (d.reverse) {
    for (int c = 0; c < d.copies; ++c) rod_rhs(d, d.s_flip - s, yy + c * dim, dd + c * dim);
    for (int i = 0; i < d.copies * dim; ++i) dd[i] = -dd[i];
    return 0;
  }
  for (int c = 0; c < d.copies; ++c) rod_rhs(d, s, yy + c * dim, dd + c * dim);
  return 0;
}

inline void sundials_silent(int, const char*, const char*, char*, void*) {}

}  // namespace ctrforce::detail
