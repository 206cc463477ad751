// ctrforce — the conjugate-point stability test of a Cosserat equilibrium: one pass with its
// Jacobi fields from the tip to the base over the samples the last recorded shooting pass left
// in the workspace (docs/explanation/stability.md).
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/cosserat/shooting.hpp"
#include "ctrforce/cosserat/types.hpp"

namespace ctrforce {
namespace detail {

/// The running minimum of a determinant D sampled along a sweep (D = 1 where it starts), its
/// sign changes, and a parabola through the last three samples at each local minimum, so that
/// a double zero (D touching zero, e.g. a straight rod compressed in two planes at once) or two
/// close ones between samples are not stepped over.
class MarginTracker {
 public:
  MarginTracker(CosseratStability& out, double s_start);
  /// Sample at sweep coordinate x (increasing) and arc length s.
  void add(double x, double s, double D);

  /// D has a kink here (a section boundary): no parabola through samples on both sides.
  void kink() { have_ = std::min(have_, 1); }

 private:
  void lower(double D, double s);
  CosseratStability& out_;
  double previous_ = 1.0, x1_ = 0.0, D1_ = 1.0, x2_ = 0.0, D2_ = 1.0, s1_ = 0.0;
  int have_ = 1;  // the implicit D = 1 at x = 0
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE MarginTracker::MarginTracker(CosseratStability& out, double s_start) : out_(out) {
  out_.margin = 1.0;
  out_.margin_arc_length_m = s_start;
  out_.conjugate_points = 0;
}

CTRFORCE_INLINE void MarginTracker::add(double x, double s, double D) {
  if (!std::isfinite(D)) return;
  if ((D > 0.0) != (previous_ > 0.0)) ++out_.conjugate_points;
  previous_ = D;
  lower(D, s);
  if (have_ >= 2 && D1_ < D2_ && D1_ <= D) {
    const double a = ((D - D1_) / (x - x1_) - (D1_ - D2_) / (x1_ - x2_)) / (x - x2_);
    const double b = (D1_ - D2_) / (x1_ - x2_) - a * (x1_ + x2_);
    if (a > 0.0) {
      const double xv = -b / (2.0 * a);
      if (xv > x2_ && xv < x) lower(D1_ + (2.0 * a * x1_ + b) * (xv - x1_) + a * (xv - x1_) * (xv - x1_), s1_);
    }
  }
  x2_ = x1_;
  D2_ = D1_;
  x1_ = x;
  D1_ = D;
  s1_ = s;
  have_ = std::min(have_ + 1, 2);
}

CTRFORCE_INLINE void MarginTracker::lower(double D, double s) {
  if (D < out_.margin) {
    out_.margin = D;
    out_.margin_arc_length_m = s;
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

/// det(A) of a small square matrix in Eigen's fixed-size code: closed forms up to 4 x 4, a
/// first-row expansion into those at 5 x 5 (three tubes), an LU beyond. The pass takes a few
/// dozen per solve, and the dynamic-size LU was a fifth of a cold solve's pass.
CTRFORCE_INLINE double small_determinant(const Eigen::MatrixXd& A);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
template <int N>
double fixed_determinant(const Eigen::MatrixXd& A) {
  const Eigen::Matrix<double, N, N> F = A;
  if constexpr (N <= 4) {
    return F.determinant();
  } else if constexpr (N == 5) {
    double d = 0.0;
    Eigen::Matrix4d minor;
    for (int j = 0; j < 5; ++j) {
      for (int c = 0, k = 0; c < 5; ++c)
        if (c != j) minor.col(k++) = F.col(c).template tail<4>();
      d += (j % 2 == 0 ? 1.0 : -1.0) * F(0, j) * minor.determinant();
    }
    return d;
  } else {
    return F.partialPivLu().determinant();
  }
}

CTRFORCE_INLINE double small_determinant(const Eigen::MatrixXd& A) {
  switch (A.rows()) {
    case 1: return A(0, 0);
    case 2: return fixed_determinant<2>(A);
    case 3: return fixed_determinant<3>(A);
    case 4: return fixed_determinant<4>(A);
    case 5: return fixed_determinant<5>(A);
    case 6: return fixed_determinant<6>(A);
    case 7: return fixed_determinant<7>(A);
    case 8: return fixed_determinant<8>(A);
    default: return A.partialPivLu().determinant();
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

/// The stability test of the equilibrium whose samples were recorded last (see
/// CosseratStability): one pass from the tip to the base at the stability tolerance, carrying
/// the nominal state and one linearised variation (Jacobi field, rod_rhs_with_variations) per
/// configuration direction (tip tangent about the Bishop x and y axes, each tube's twist
/// where the tube ends). D(s) is the determinant of the fields' configuration parts at s
/// (tangent rotation, material twist of the tubes present), evaluated at every section end
/// and at most `stability_spacing` apart, then continued through the transmissions behind the
/// base. Does not touch the recorded samples.
class StabilityPass {
 public:
  StabilityPass(const CosseratModel& model, CosseratWorkspace& ws) : m_(model), w_(ws), L_(model.layout()) {}
  CosseratStability run();

 private:
  const CosseratModel& m_;
  CosseratWorkspace& w_;
  const CosseratLayout& L_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE CosseratStability StabilityPass::run() {
  CosseratStability out;
  if (!w_.profile_[0] || w_.rec_s_.empty()) return out;
  const int dim = L_.size(), n = L_.n, nu = m_.unknown_count();
  const FieldPass f = FieldPass::stability(L_, w_.unloaded_);
  const VariationLayout V = w_.unloaded_ ? VariationLayout::without_moments(n) : VariationLayout{n};
  const int vdim = V.size();
  // Columns 0 .. rigid - 1 are not integrated (FieldPass::stability: unloaded, a tip rotation
  // rotates the whole rod); the integrated field of column j is j - rigid.
  const int rigid = nu - f.fields;
  const double L = w_.q_.beta(0);
  OdeIntegrator& ode = *w_.profile_[w_.unloaded_];
  double* y = ode.state();
  double* v = y + dim;
  const double* tip = w_.rec_y_.data() + (w_.rec_s_.size() - 1) * dim;
  const Eigen::Matrix3d R_tip = Eigen::Map<const Eigen::Matrix3d>(tip + L_.R);
  std::copy(tip, tip + dim, y);
  std::fill(v, v + f.fields * vdim, 0.0);
  for (int j = rigid; j < 2; ++j) v[(j - rigid) * vdim + V.phi + j] = 1.0;  // tip tangent rotated about Bishop x, y
  MarginTracker track(out, L);
  Eigen::MatrixXd U(nu, nu);
  Eigen::MatrixXd shifted(nu, nu);
  Eigen::VectorXd dy;  // the rate of an exact or Euler step
  double last_D = 1.0;
  auto configuration = [&](int present) {  // U(s): columns = fields started so far, in angle units
    const int size = 2 + present;
    U.setZero(size, size);
    for (int j = 0; j < rigid; ++j) {  // the rotation R(s)^T R(L) e_j, no twist
      const Eigen::Vector3d phi = Eigen::Map<const Eigen::Matrix3d>(y + L_.R).transpose() * R_tip.col(j);
      U(0, j) = phi.x();
      U(1, j) = phi.y();
      for (int i = 0; i < present; ++i) U(2 + i, j) = phi.z();
    }
    for (int j = rigid; j < size; ++j) {
      const double* vc = v + (j - rigid) * vdim;
      U(0, j) = vc[V.phi + 0];
      U(1, j) = vc[V.phi + 1];
      // Material twist of tube i: Bishop-relative twist plus the Bishop frame's own rotation.
      for (int i = 0; i < present; ++i) U(2 + i, j) = vc[V.theta + i] + vc[V.phi + 2];
    }
    return small_determinant(U);
  };
  w_.data_.variations = f.fields;
  w_.data_.unloaded = w_.unloaded_;
  w_.data_.torsion = false;
  w_.data_.reverse = true;
  w_.data_.s_flip = L;
  struct Restore {  // the forward passes must not see the reversal
    RhsData& d;
    ~Restore() {
      d.reverse = false;
      d.variations = 0;
      d.unloaded = false;
    }
  } restore{w_.data_};
  ode.begin();
  // Points no denser than the shape's own output.
  const double spacing = std::max(m_.options().stability_spacing, m_.options().output_spacing);
  int present = 0;
  for (int k = static_cast<int>(w_.sections_.size()) - 1; k >= 0; --k) {
    const Section& g = w_.sections_geom_[k];
    w_.data_.section = &w_.sections_[k];
    for (; present < g.tube_count; ++present)  // tube ends here
      v[(present + 2 - rigid) * vdim + V.theta + present] = 1.0;
    const double t0 = L - g.s_end, t1 = L - g.s_begin, len = g.length();
    // Unloaded, where no tube present is curved, the right-hand side is constant along the
    // section (no curvature: a fixed frame, twists at constant rates, fields alike): its steps
    // are exact. Otherwise a section too short for the integrator takes one Euler step.
    const SectionData& sd = w_.sections_[k];
    const bool constant = w_.unloaded_ && (sd.kappa.head(sd.tube_count).array() == 0.0).all();
    if (len < 1e-9 || constant) {
      dy.resize(ode.size());
      state_rhs(w_.data_, g.s_end, y, dy.data());
    }
    if (len < 1e-9) {
      for (int i = 0; i < ode.size(); ++i) y[i] -= len * dy(i);
      continue;
    }
    if (!constant && !ode.restart(t0, t1, false)) return out;
    track.kink();
    const int pieces = std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9)));
    double t_last = t0;
    for (int p = 1; p <= pieces; ++p) {
      const double t = p == pieces ? t1 : t0 + len * p / pieces;
      if (constant)
        for (int i = 0; i < ode.size(); ++i) y[i] -= (t - t_last) * dy(i);
      else if (!ode.advance(t))
        return out;
      t_last = t;
      if (!Eigen::Map<const Eigen::VectorXd>(y, ode.size()).allFinite()) return out;
      track.add(t, L - t, configuration(present));
    }
  }
  // The transmissions behind the base only twist, at their constant u_iz(0): continue each
  // tube's twist variation over its transmission length (all in proportion, tau in [0, 1]).
  const double D0 = configuration(n);
  Eigen::MatrixXd U0 = U, T = Eigen::MatrixXd::Zero(nu, nu);
  bool transmission = false;
  for (int i = 0; i < n; ++i) {
    const double lt = m_.robot().tubes[i].length() - w_.q_.beta(i);
    if (lt <= 0.0) continue;
    transmission = true;
    for (int j = rigid; j < nu; ++j) T(2 + i, j) = lt * v[(j - rigid) * vdim + V.uz() + i];
  }
  track.kink();
  if (transmission)
    for (int k = 1; k <= 16; ++k) {
      shifted = U0 - (k / 16.0) * T;
      last_D = small_determinant(shifted);
      track.add(L + k / 16.0, 0.0, last_D);
    }
  out.base_determinant = transmission ? last_D : D0;
  out.computed = std::isfinite(out.base_determinant);
  out.stable = out.computed && out.margin > m_.options().stability_threshold;
  return out;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace detail
}  // namespace ctrforce
