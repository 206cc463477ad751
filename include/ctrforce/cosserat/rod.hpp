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

/// Index map of the torsion state of an unloaded rod (UnloadedShooting): the tubes' twists and
/// torsions alone, the tail of a CosseratLayout; its Jacobi fields have the same layout.
struct TorsionLayout {
  int n = 0;
  static constexpr int theta = 0;
  int uz() const { return n; }
  int size() const { return 2 * n; }
};

/// Index map of one linearised variation of a copy (a Jacobi field): the rotation dphi of the
/// frame in its own axes (dR = R [dphi]x), dm, dtheta and duz. Position variations are left
/// out: nothing the stability test or the boundary residual reads depends on them.
struct VariationLayout {
  int n = 0;
  int m = 3, theta = 6;  // m < 0: no moment part (without_moments)
  static constexpr int phi = 0;
  /// The fields of an unloaded rod about an equilibrium without moment, along variations that
  /// keep the base moment zero: with no force anywhere dm' = -(dR e3) x n - e3 x dn = 0, so the
  /// moment part stays zero and is left out (docs/explanation/models.md, "Unloaded robots").
  static VariationLayout without_moments(int n) { return {n, -1, 3}; }
  bool moments() const { return m >= 0; }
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
  /// The variations are VariationLayout::without_moments: the rod carries no force and the
  /// nominal no moment (its moment terms are dropped).
  bool unloaded = false;
  VariationLayout field_layout() const {
    return unloaded ? VariationLayout::without_moments(layout.n) : VariationLayout{layout.n};
  }
  /// The state is an unloaded rod's torsion state (TorsionLayout, m = 0) and `variations`
  /// fields of the same layout.
  bool torsion = false;
  /// Integrate from the tip toward the base: the integrator's variable is t = s_flip - s.
  bool reverse = false;
  double s_flip = 0.0;

  /// The number of values the state holds.
  int state_size() const {
    if (torsion) return (1 + variations) * TorsionLayout{layout.n}.size();
    if (variations > 0) return layout.size() + variations * field_layout().size();
    return copies * layout.size();
  }
};

/// The frame's part of the nominal that rod_rhs_impl's `at_nominal` sees (none for a torsion
/// state).
struct FrameTerms {
  const Eigen::Map<const Eigen::Matrix3d>& R;
  const Eigen::Vector3d& mB;  // R^T m
  const Eigen::Vector3d& n;   // internal force
};
struct NoFrame {};

/// Right-hand side of one copy: reads like Rucker 2010 (see the file header). Frame: the full
/// state (CosseratLayout); without it the torsion state of an unloaded rod (TorsionLayout,
/// m = 0: the curvature is the precurvatures' alone). `at_nominal(ux, uy, sn, cs, frame)`
/// sees the Bishop curvature, the tubes' sines and cosines and the frame's terms (FrameTerms
/// or NoFrame) before the last loop overwrites them (rod_rhs_with_variations linearises
/// about them).
template <bool Frame, typename AtNominal>
inline void rod_rhs_impl(const RhsData& d, double s, const double* y, double* dy, AtNominal&& at_nominal) {
  const CosseratLayout& L = d.layout;
  const SectionData& sec = *d.section;
  constexpr int kTheta = Frame ? CosseratLayout::theta : TorsionLayout::theta;
  const double* theta = y + kTheta;
  const double* uz = y + kTheta + L.n;
  double ux = 0.0, uy = 0.0;
  Eigen::Vector3d mB;  // set with a frame only
  if constexpr (Frame) {
    mB = Eigen::Map<const Eigen::Matrix3d>(y + L.R).transpose() * Eigen::Map<const Eigen::Vector3d>(y + L.m);
    ux = mB.x();
    uy = mB.y();
  }
  // Each tube's sine and cosine once, kept in its output slots until the second loop (they
  // were a fifth of a solve computed twice); a straight tube here needs neither.
  double* sin_theta = dy + kTheta;
  double* cos_theta = dy + kTheta + L.n;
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

  if constexpr (Frame) {
    Eigen::Map<const Eigen::Matrix3d> R(y + L.R);
    const Eigen::Vector3d n = sec.n_mid + (sec.s_mid - s) * sec.w;
    const Eigen::Vector3d e3 = R.col(2);
    Eigen::Map<Eigen::Vector3d>(dy + L.p) = e3;
    Eigen::Map<Eigen::Matrix3d> dR(dy + L.R);
    dR.col(0) = -uy * e3;
    dR.col(1) = ux * e3;
    dR.col(2) = uy * R.col(0) - ux * R.col(1);
    Eigen::Map<Eigen::Vector3d>(dy + L.m) = -e3.cross(n);
    at_nominal(ux, uy, static_cast<const double*>(sin_theta), static_cast<const double*>(cos_theta),
               FrameTerms{R, mB, n});
  } else {
    at_nominal(ux, uy, static_cast<const double*>(sin_theta), static_cast<const double*>(cos_theta), NoFrame{});
  }
  for (int i = 0; i < L.n; ++i) {
    if (i < sec.tube_count) {
      const double uix = cos_theta[i] * ux + sin_theta[i] * uy;
      dy[kTheta + i] = uz[i];
      dy[kTheta + L.n + i] = d.EI_over_GJ(i) * sec.kappa(i) * uix;
    } else {
      dy[kTheta + i] = 0.0;
      dy[kTheta + L.n + i] = 0.0;
    }
  }
}

inline void rod_rhs(const RhsData& d, double s, const double* y, double* dy) {
  rod_rhs_impl<true>(d, s, y, dy, [](auto&&...) {});
}

/// Which Jacobi fields rod_rhs_with_variations_impl integrates: VariationLayout (Full),
/// VariationLayout::without_moments, or TorsionLayout fields of a torsion state.
enum class FieldKind { Full, WithoutMoments, Torsion };

/// The nominal copy y and the derivatives of d.variations linearised variations v of it (the
/// Jacobi equations of the rod: dy's exact directional derivatives, no difference quotients).
template <FieldKind K>
inline void rod_rhs_with_variations_impl(const RhsData& d, double s, const double* y, double* dy, const double* v,
                                         double* dv) {
  // The offsets as constants (the layouts', fixed by K): runtime ones cost 3 %.
  constexpr bool kPhi = K != FieldKind::Torsion, kMoments = K == FieldKind::Full;
  constexpr int phi = VariationLayout::phi, m = 3, theta = kMoments ? 6 : kPhi ? 3 : 0;
  const int n_tubes = d.layout.n, uz = theta + n_tubes, vdim = theta + 2 * n_tubes;
  auto linearise = [&](double ux, double uy, const double* sn, const double* cs, const auto& frame) {
    // Scalar code: the fields are a fifth of a cold solve, and Eigen's small fixed-size maps
    // cost three times the arithmetic here.
    const SectionData& sec = *d.section;
    const double inv_EI = 1.0 / sec.sum_EI;
    // The frame's terms once per call: dm' = phi_x a - phi_y b, and R's first two columns.
    Eigen::Vector3d a, b, mB;  // set with moments only
    double r00, r10, r20, r01, r11, r21;
    if constexpr (kMoments) {
      const auto& R = frame.R;
      a = R.col(1).cross(frame.n);
      b = R.col(0).cross(frame.n);
      mB = frame.mB;
      r00 = R(0, 0), r10 = R(1, 0), r20 = R(2, 0), r01 = R(0, 1), r11 = R(1, 1), r21 = R(2, 1);
    }
    for (int c = 0; c < d.variations; ++c) {
      const double* vc = v + c * vdim;
      double* dc = dv + c * vdim;
      // (R^T dm + mB x phi)_xy, less the tubes' precurvature terms, over sum EI
      double dux = 0.0, duy = 0.0;
      if constexpr (kMoments) {
        const double px = vc[phi], py = vc[phi + 1], pz = vc[phi + 2];
        const double mx = vc[m], my = vc[m + 1], mz = vc[m + 2];
        dux = r00 * mx + r10 * my + r20 * mz + mB.y() * pz - mB.z() * py;
        duy = r01 * mx + r11 * my + r21 * mz + mB.z() * px - mB.x() * pz;
        for (int k = 0; k < 3; ++k) dc[m + k] = px * a(k) - py * b(k);  // -(R (phi x e3)) x n
      }
      for (int i = 0; i < sec.tube_count; ++i) {
        const double k = d.EI(i) * sec.kappa(i) * vc[theta + i];
        dux -= k * cs[i];
        duy -= k * sn[i];
      }
      dux *= inv_EI;
      duy *= inv_EI;
      if constexpr (kPhi) {
        const double px = vc[phi], py = vc[phi + 1], pz = vc[phi + 2];
        dc[phi] = dux - uy * pz;  // du - u x phi
        dc[phi + 1] = duy + ux * pz;
        dc[phi + 2] = uy * px - ux * py;
      }
      for (int i = 0; i < n_tubes; ++i) {
        if (i < sec.tube_count) {
          const double dtheta = vc[theta + i];
          const double duix = cs[i] * dux + sn[i] * duy + (cs[i] * uy - sn[i] * ux) * dtheta;
          dc[theta + i] = vc[uz + i];
          dc[uz + i] = d.EI_over_GJ(i) * sec.kappa(i) * duix;
        } else {
          dc[theta + i] = 0.0;
          dc[uz + i] = 0.0;
        }
      }
    }
  };
  rod_rhs_impl<K != FieldKind::Torsion>(d, s, y, dy, linearise);
}

inline void rod_rhs_with_variations(const RhsData& d, double s, const double* y, double* dy, const double* v,
                                    double* dv) {
  if (d.unloaded)
    rod_rhs_with_variations_impl<FieldKind::WithoutMoments>(d, s, y, dy, v, dv);
  else
    rod_rhs_with_variations_impl<FieldKind::Full>(d, s, y, dy, v, dv);
}

/// The right-hand side of the whole state d describes (copies, a nominal and its fields, or a
/// torsion state), at rod arc length s.
inline void state_rhs(const RhsData& d, double s, const double* y, double* dy) {
  if (d.torsion) {
    const int dim = TorsionLayout{d.layout.n}.size();
    rod_rhs_with_variations_impl<FieldKind::Torsion>(d, s, y, dy, y + dim, dy + dim);
    return;
  }
  const int dim = d.layout.size();
  if (d.variations > 0) {
    rod_rhs_with_variations(d, s, y, dy, y + dim, dy + dim);
    return;
  }
  for (int c = 0; c < d.copies; ++c) rod_rhs(d, s, y + c * dim, dy + c * dim);
}

inline int sundials_rhs(sunrealtype s, N_Vector y, N_Vector ydot, void* user) {
  const auto& d = *static_cast<const RhsData*>(user);
  double* dd = NV_DATA_S(ydot);  // serial vectors (nvec::make): no call into the library
  state_rhs(d, d.reverse ? d.s_flip - s : s, NV_DATA_S(y), dd);
  if (d.reverse)
    for (sunindextype i = 0, size = NV_LENGTH_S(ydot); i < size; ++i) dd[i] = -dd[i];
  return 0;
}

inline void sundials_silent(int, const char*, const char*, char*, void*) {}

}  // namespace ctrforce::detail
