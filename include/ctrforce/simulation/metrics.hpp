// ctrforce — how estimates are scored against the truth: one definition of each figure, used
// by the demo, the report, the tracking benchmark and the studies (Python: ctrforce.metrics).
// Arrays hold one (x, y, z) row per sample; `mask` selects the samples scored (empty: all).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Core>

#include "ctrforce/core/errors.hpp"

namespace ctrforce::metrics {

using Rows = Eigen::Matrix<double, Eigen::Dynamic, 3>;  ///< one (x, y, z) row per sample
using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;     ///< the samples scored (empty: all)

namespace detail {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

inline void check(const char* what, const Rows& a, const Rows& b, const Mask& mask) {
  if (a.rows() != b.rows() || (mask.size() != 0 && mask.size() != a.rows()))
    throw InputError(std::string("metrics.") + what + ": " + std::to_string(a.rows()) + " and " +
                     std::to_string(b.rows()) + " samples" +
                     (mask.size() ? ", a mask of " + std::to_string(mask.size()) : std::string()) +
                     ": give one row per sample to each");
}
inline bool scored(const Mask& mask, Eigen::Index i) { return mask.size() == 0 || mask(i); }
}  // namespace detail

/// J_e of each sample: |tip - true_tip| / beta_1 (the paper's normalised tip error).
inline Eigen::VectorXd tip_error(const Rows& tip, const Rows& true_tip, const Eigen::VectorXd& beta1) {
  detail::check("tip_error", tip, true_tip, {});
  if (beta1.size() != tip.rows())
    throw InputError("metrics.tip_error: " + std::to_string(beta1.size()) + " lengths for " +
                     std::to_string(tip.rows()) + " samples");
  return ((tip - true_tip).rowwise().norm().array() / beta1.array()).matrix();
}

/// Mean |F - F_true| over the scored samples relative to the RMS |F_true| over them: the error of
/// a force that varies, vanishes or turns (the tracking benchmark, the studies).
inline double force_error_of_rms_force(const Rows& force, const Rows& true_force, const Mask& mask = {}) {
  detail::check("force_error_of_rms_force", force, true_force, mask);
  double err = 0, square = 0;
  long n = 0;
  for (Eigen::Index i = 0; i < force.rows(); ++i)
    if (detail::scored(mask, i)) {
      err += (force.row(i) - true_force.row(i)).norm();
      square += true_force.row(i).squaredNorm();
      ++n;
    }
  return n && square > 0 ? err / n / std::sqrt(square / n) : detail::kNaN;
}

/// Mean over the scored samples of |F - F_true| / |F_true| (samples without a true force left
/// out): the relative error of a force that does not vanish (the experiment's hung weights).
inline double mean_relative_force_error(const Rows& force, const Rows& true_force, const Mask& mask = {}) {
  detail::check("mean_relative_force_error", force, true_force, mask);
  double sum = 0;
  long n = 0;
  for (Eigen::Index i = 0; i < force.rows(); ++i)
    if (detail::scored(mask, i) && true_force.row(i).norm() > 0) {
      sum += (force.row(i) - true_force.row(i)).norm() / true_force.row(i).norm();
      ++n;
    }
  return n ? sum / n : detail::kNaN;
}

/// The mean force over the scored samples against the mean true force: the relative error of its
/// magnitude and the angle between them (a constant force: the demo).
struct MeanForceError {
  double magnitude = detail::kNaN;  ///< | |mean F| - |mean F_true| | / |mean F_true|
  double angle_deg = detail::kNaN;  ///< between mean F and mean F_true
};
inline MeanForceError mean_force_error(const Rows& force, const Rows& true_force, const Mask& mask = {}) {
  detail::check("mean_force_error", force, true_force, mask);
  Eigen::RowVector3d f = Eigen::RowVector3d::Zero(), t = Eigen::RowVector3d::Zero();
  long n = 0;
  for (Eigen::Index i = 0; i < force.rows(); ++i)
    if (detail::scored(mask, i)) {
      f += force.row(i);
      t += true_force.row(i);
      ++n;
    }
  MeanForceError out;
  if (!n || t.norm() == 0 || f.norm() == 0) return out;
  out.magnitude = std::abs(f.norm() - t.norm()) / t.norm();
  out.angle_deg = std::acos(std::clamp(f.normalized().dot(t.normalized()), -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
  return out;
}

/// The part of F - F_true normal to the backbone (`tangent`: a unit row per sample, e.g. the tip
/// tangent), mean over the scored samples, relative to the RMS |F_true| and to the RMS lateral
/// true force.
struct LateralForceError {
  double of_force = detail::kNaN;    ///< relative to the RMS |F_true|
  double of_lateral = detail::kNaN;  ///< relative to the RMS lateral part of F_true
};
inline LateralForceError lateral_force_error(const Rows& force, const Rows& true_force, const Rows& tangent,
                                             const Mask& mask = {}) {
  detail::check("lateral_force_error", force, true_force, mask);
  detail::check("lateral_force_error", force, tangent, mask);
  double err = 0, square = 0, lateral_square = 0;
  long n = 0;
  for (Eigen::Index i = 0; i < force.rows(); ++i) {
    if (!detail::scored(mask, i)) continue;
    const Eigen::RowVector3d z = tangent.row(i), e = force.row(i) - true_force.row(i), t = true_force.row(i);
    err += (e - e.dot(z) * z).norm();
    square += t.squaredNorm();
    lateral_square += (t - t.dot(z) * z).squaredNorm();
    ++n;
  }
  LateralForceError out;
  if (!n) return out;
  if (square > 0) out.of_force = err / n / std::sqrt(square / n);
  if (lateral_square > 0) out.of_lateral = err / n / std::sqrt(lateral_square / n);
  return out;
}

/// Fraction of the scored samples whose 1-sigma band holds the truth, per component x, y, z.
inline Eigen::Vector3d coverage(const Rows& force, const Rows& true_force, const Rows& force_std,
                                const Mask& mask = {}) {
  detail::check("coverage", force, true_force, mask);
  detail::check("coverage", force, force_std, mask);
  Eigen::Vector3d held = Eigen::Vector3d::Zero();
  long n = 0;
  for (Eigen::Index i = 0; i < force.rows(); ++i)
    if (detail::scored(mask, i)) {
      for (int c = 0; c < 3; ++c) held(c) += std::abs(force(i, c) - true_force(i, c)) <= force_std(i, c) ? 1 : 0;
      ++n;
    }
  return n ? Eigen::Vector3d(held / n) : Eigen::Vector3d::Constant(detail::kNaN);
}

/// Samples from `onset` until |F - F_true| stays within `tolerance` |F_true(onset)| for `hold`
/// samples in a row (the samples to the end if it never does).
inline long settle_samples(const Rows& force, const Rows& true_force, long onset, double tolerance = 0.3,
                           long hold = 10) {
  detail::check("settle_samples", force, true_force, {});
  const long n = static_cast<long>(force.rows());
  if (onset < 0 || onset >= n)
    throw InputError("metrics.settle_samples: onset " + std::to_string(onset) + " outside the " + std::to_string(n) +
                     " samples");
  const double bound = tolerance * true_force.row(onset).norm();
  for (long j = onset; j < n; ++j) {
    long k = j;
    while (k < n && k < j + hold && (force.row(k) - true_force.row(k)).norm() <= bound) ++k;
    if (k == std::min(n, j + hold)) return j - onset;
  }
  return n - onset;
}

/// Mean |F| over the samples [release + after, release + after + window) relative to |F_true|
/// just before the release: what the estimate keeps of a force that is gone.
inline double left_after_release(const Rows& force, const Rows& true_force, long release, long after = 20,
                                 long window = 10) {
  detail::check("left_after_release", force, true_force, {});
  const long n = static_cast<long>(force.rows());
  if (release < 1 || release >= n)
    throw InputError("metrics.left_after_release: release " + std::to_string(release) + " outside samples 1.." +
                     std::to_string(n - 1));
  const long a = std::min(release + after, n - 1), b = std::min(release + after + window, n);
  double sum = 0;
  for (long k = a; k < b; ++k) sum += force.row(k).norm();
  const double before = true_force.row(release - 1).norm();
  return b > a && before > 0 ? sum / (b - a) / before : detail::kNaN;
}

}  // namespace ctrforce::metrics
