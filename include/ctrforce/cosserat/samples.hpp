// ctrforce — the backbone samples the last recorded shooting pass left in a Cosserat workspace,
// read back: position and internal force along s, the total potential energy, the result.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/cosserat/shooting.hpp"
#include "ctrforce/cosserat/types.hpp"

namespace ctrforce {
namespace detail {

/// A read-only view of the recorded samples (valid while the workspace holds them).
class RecordedSamples {
 public:
  RecordedSamples(const CosseratModel& model, const CosseratWorkspace& ws) : m_(model), w_(ws), L_(model.layout()) {}

  /// Backbone position at s, linear between samples (loads and section ends sit on samples).
  Eigen::Vector3d position(double s) const;

  /// Internal force n(s) in the world frame, in closed form from the sections' loads.
  Eigen::Vector3d internal_force(double s) const;

  /// Total potential energy (J) of the recorded samples under `loads` (the full, unscaled
  /// loads the samples were solved for): trapezoidal quadrature per sample interval (samples
  /// include every transition point, so the integrand is smooth inside each interval).
  double energy(const Loads& loads) const;

  /// The samples as a result (s, position, rotation, torsion, twist, moment, force).
  void fill(CosseratResult& out) const;

 private:
  const CosseratModel& m_;
  const CosseratWorkspace& w_;
  const CosseratLayout& L_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE double RecordedSamples::energy(const Loads& loads) const {
  const auto& rs = w_.rec_s_;
  const int dim = L_.size();
  const auto& secs = w_.sections_geom_;
  // Elastic energy per length at sample j with section sec's tubes and precurvatures:
  // sum_i 1/2 E_i I_i |Rz(theta_i)^T u - kappa_i e_y|^2 + 1/2 G_i J_i u_iz^2, expanded so that
  // each tube's angle needs one sine and one cosine.
  std::vector<double> sn(L_.n), cs(L_.n);
  auto density = [&](std::size_t j, const Section& sec) {
    const double* y = w_.rec_y_.data() + j * dim;
    Eigen::Map<const Eigen::Matrix3d> R(y + L_.R);
    Eigen::Map<const Eigen::Vector3d> m(y + L_.m);
    const Eigen::Vector3d mB = R.transpose() * m;
    double ux = mB.x(), uy = mB.y(), sum_EI = 0.0;
    for (int i = 0; i < sec.tube_count; ++i) {
      const double k = m_.EI()(i) * sec.precurvature(i), th = y[L_.theta + i];
      sn[i] = std::sin(th);
      cs[i] = std::cos(th);
      ux -= k * sn[i];
      uy += k * cs[i];
      sum_EI += m_.EI()(i);
    }
    ux /= sum_EI;
    uy /= sum_EI;
    double e = 0.0;
    for (int i = 0; i < sec.tube_count; ++i) {
      const double kap = sec.precurvature(i), uz = y[L_.uz() + i];
      const double uy_material = -sn[i] * ux + cs[i] * uy;
      e += 0.5 * m_.EI()(i) * (ux * ux + uy * uy - 2.0 * kap * uy_material + kap * kap) + 0.5 * m_.GJ()(i) * uz * uz;
    }
    return e;
  };
  double E = 0.0;
  std::size_t k = 0, cached_section = secs.size();
  double right = 0.0;  // the density at sample j - 1 of section cached_section
  for (std::size_t j = 1; j < rs.size(); ++j) {
    const double mid = 0.5 * (rs[j - 1] + rs[j]);
    while (k + 1 < secs.size() && mid > secs[k].s_end) ++k;
    const double left = cached_section == k ? right : density(j - 1, secs[k]);
    right = density(j, secs[k]);
    cached_section = k;
    E += 0.5 * (left + right) * (rs[j] - rs[j - 1]);
    for (const auto& d : loads.distributed_forces) {
      const double a = std::max(rs[j - 1], d.s_begin), b = std::min(rs[j], d.s_end);
      if (b > a) E -= (b - a) * d.force_per_length_world.dot(0.5 * (position(a) + position(b)));
    }
  }
  for (int i = 0; i < L_.n; ++i) {  // the transmission behind the base twists uniformly
    const double uz0 = w_.rec_y_[L_.uz() + i];
    E += 0.5 * m_.GJ()(i) * (m_.robot().tubes[i].length() - w_.q_.beta(i)) * uz0 * uz0;
  }
  for (const auto& f : loads.point_forces) E -= f.force_world.dot(position(f.s));
  return E;
}

CTRFORCE_INLINE void RecordedSamples::fill(CosseratResult& out) const {
  const std::vector<double>& s = w_.rec_s_;
  const int N = static_cast<int>(s.size());
  const int n = L_.n;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.s.resize(N);
  out.position.resize(3, N);
  out.rotation.resize(N);
  out.torsion.resize(n, N);
  out.twist.resize(n, N);
  out.moment_world.resize(3, N);
  out.force_world.resize(3, N);
  const double tol = 1e-12 * std::max(1.0, w_.q_.beta(0));
  for (int k = 0; k < N; ++k) {
    Eigen::Map<const Eigen::VectorXd> y(w_.rec_y_.data() + k * L_.size(), L_.size());
    out.s(k) = s[k];
    out.position.col(k) = y.segment<3>(L_.p);
    out.rotation[k] = Eigen::Map<const Eigen::Matrix3d>(y.data() + L_.R);
    out.moment_world.col(k) = y.segment<3>(L_.m);
    out.force_world.col(k) = internal_force(s[k]);
    for (int i = 0; i < n; ++i) {
      const bool present = s[k] <= w_.q_.beta(i) + tol;
      out.torsion(i, k) = present ? y(L_.uz() + i) : nan;
      out.twist(i, k) = present ? y(L_.theta + i) : nan;
    }
  }
}

CTRFORCE_INLINE Eigen::Vector3d RecordedSamples::position(double s) const {
  const auto& rs = w_.rec_s_;
  const auto& ry = w_.rec_y_;
  const int dim = L_.size();
  const auto it = std::lower_bound(rs.begin(), rs.end(), s);
  const std::size_t k = std::min<std::size_t>(it - rs.begin(), rs.size() - 1);
  Eigen::Map<const Eigen::Vector3d> pk(ry.data() + k * dim + L_.p);
  if (k == 0 || rs[k] - s <= 0.0) return Eigen::Vector3d(pk);
  Eigen::Map<const Eigen::Vector3d> pj(ry.data() + (k - 1) * dim + L_.p);
  const double t = (s - rs[k - 1]) / (rs[k] - rs[k - 1]);
  return Eigen::Vector3d((1 - t) * pj + t * pk);
}

CTRFORCE_INLINE Eigen::Vector3d RecordedSamples::internal_force(double s) const {
  // Sections hold the force in closed form; pick the section containing s (the proximal one
  // at a boundary, i.e. the value just before a distal point force).
  const auto& secs = w_.sections_;
  for (std::size_t k = 0; k < secs.size(); ++k)
    if (s <= w_.sections_geom_[k].s_end || k + 1 == secs.size()) return secs[k].n_mid + (secs[k].s_mid - s) * secs[k].w;
  return Eigen::Vector3d::Zero();
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace detail
}  // namespace ctrforce
