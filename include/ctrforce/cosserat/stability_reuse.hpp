// ctrforce — carrying a stability verdict along a warm-started path: the conjugate-point pass
// (StabilityPass, stability_pass.hpp) runs where the margin could have moved, and the last verdict is
// carried where it could not (CosseratOptions::stability_reuse).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat/types.hpp"

namespace ctrforce::detail {

/// Along a continuous path an equilibrium loses stability where D at the actuators (the base
/// determinant) goes through zero, and the margin (the smallest D, at most 1 and at most the
/// base determinant) follows it down. Both are continuous functions of the equilibrium, which
/// the dimensionless coordinates z = [x L, alpha, beta / L, s_k / L, f_k L^2 / EI,
/// w_k L^3 / EI] fix (x: the scaled shooting unknowns, base moments / EI). Between two tested
/// equilibria of one path each moved at a rate |dD| / |dz|; the next equilibrium, at distance d
/// from the last tested one, keeps that verdict when even twice those rates (at least kMinRate)
/// cannot have taken more than half of either value, for a margin of at least kMinMargin, at
/// most kMaxCarried times in a row and never farther than kMaxDistance. Anything else (a cold
/// start, a jump of Newton to another branch, a new load, a small margin) is tested. Measured
/// against fresh tests: `Stability.CarriedVerdictsAgreeWithFreshTests`. The distance from the
/// last test is what bounds the extrapolation; the count only refreshes the rates now and then
/// (at 16 it, not the distance, ended the carries on the paper's path: tests were 13 % of a
/// warm solve's instructions at the matched-accuracy settings, BENCHMARKS.md).
class StabilityReuse {
 public:
  static constexpr double kMinMargin = 0.1;
  static constexpr double kMinRate = 1.0;
  static constexpr double kSafety = 2.0;
  static constexpr double kMaxDistance = 0.1;
  static constexpr int kMaxCarried = 64;

  /// The coordinates z of an equilibrium (x: scaled unknowns; ei: their moment scale).
  static Eigen::VectorXd coordinates(const Actuation& q, const Loads& loads, const Eigen::VectorXd& x, double ei);

  /// The verdict for the equilibrium at z, if the last tested one may be carried there.
  bool carry(const Eigen::VectorXd& z, CosseratStability& out);

  /// A fresh test at z; `continues` when it follows the last one on the same warm path.
  void record(const Eigen::VectorXd& z, const CosseratStability& tested, bool continues);

  void reset() { valid_ = false; }

 private:
  bool valid_ = false;
  Eigen::VectorXd z_;
  CosseratStability verdict_;
  double margin_rate_ = std::numeric_limits<double>::quiet_NaN();
  double base_rate_ = std::numeric_limits<double>::quiet_NaN();
  int carried_ = 0;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE Eigen::VectorXd StabilityReuse::coordinates(const Actuation& q, const Loads& loads,
                                                            const Eigen::VectorXd& x, double ei) {
  const int n = static_cast<int>(q.alpha.size());
  const double L = q.robot_length();
  const Eigen::Index size = x.size() + 2 * n + 4 * static_cast<Eigen::Index>(loads.point_forces.size()) +
                            5 * static_cast<Eigen::Index>(loads.distributed_forces.size());
  Eigen::VectorXd z(size);
  Eigen::Index k = 0;
  z.segment(k, x.size()) = x * L;
  k += x.size();
  z.segment(k, n) = q.alpha;
  k += n;
  z.segment(k, n) = q.beta / L;
  k += n;
  for (const auto& f : loads.point_forces) {
    z(k++) = f.s / L;
    z.segment<3>(k) = f.force_world * L * L / ei;
    k += 3;
  }
  for (const auto& d : loads.distributed_forces) {
    z(k++) = d.s_begin / L;
    z(k++) = d.s_end / L;
    z.segment<3>(k) = d.force_per_length_world * L * L * L / ei;
    k += 3;
  }
  return z;
}

CTRFORCE_INLINE bool StabilityReuse::carry(const Eigen::VectorXd& z, CosseratStability& out) {
  if (!valid_ || z.size() != z_.size() || std::isnan(margin_rate_) || !verdict_.stable) return false;
  if (verdict_.margin < kMinMargin || carried_ >= kMaxCarried) return false;
  const double d = (z - z_).norm();
  auto keeps = [&](double value, double rate) { return kSafety * std::max(rate, kMinRate) * d <= 0.5 * value; };
  if (!(d <= kMaxDistance) || !keeps(verdict_.margin, margin_rate_) || !keeps(verdict_.base_determinant, base_rate_))
    return false;
  ++carried_;
  out = verdict_;
  out.carried = true;
  return true;
}

CTRFORCE_INLINE void StabilityReuse::record(const Eigen::VectorXd& z, const CosseratStability& tested, bool continues) {
  if (!tested.computed) {
    valid_ = false;
    return;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  double margin_rate = nan, base_rate = nan;
  if (continues && valid_ && z.size() == z_.size()) {
    const double d = (z - z_).norm();
    auto rate = [&](double now, double before, double previous_rate) {
      double r = d > 0.0 ? std::abs(now - before) / d : previous_rate;
      return std::isnan(previous_rate) ? r : std::max(r, 0.5 * previous_rate);  // forget slowly
    };
    margin_rate = rate(tested.margin, verdict_.margin, margin_rate_);
    base_rate = rate(tested.base_determinant, verdict_.base_determinant, base_rate_);
  }
  valid_ = std::isfinite(tested.margin) && std::isfinite(tested.base_determinant);
  z_ = z;
  verdict_ = tested;
  margin_rate_ = margin_rate;
  base_rate_ = base_rate;
  carried_ = 0;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace ctrforce::detail
