// ctrforce — the iekf's noise levels learned from the data (issue 25): the tracker noise per
// sensor and the intensity omega_F of the random-walk forces, each with exponential forgetting
// over noise_window samples, so that the defaults need neither. A value the user gives
// (position_noise > 0, omega_F > 0) is held instead.
//
// Tracker noise, three estimators (noise_learning):
// - differences (default): the larger of two estimates, each blind to the filter's lag behind a
//   changing force (noise_differences.hpp): the measurements' second differences less the
//   actuation's, |d_k|^2 over 18 coordinates (the noise), and the post-fit residual outside the
//   column space of H, |e_out,k|^2 over tr(P_out,kk) (the noise and the model's misfit).
// - residual: post-fit residuals e, per sensor sigma_k^2 = sum |e_k|^2 / sum (3 - t_k),
//   t_k = tr(H~_k P+ H~_k^T) the share of the 3 coordinates' noise the fit absorbed (whitened).
//   E|e_k|^2 = sigma^2 (3 - t_k) for a consistent filter; the ratio is the fixed point of the
//   variational-Bayes adaptive Kalman filter (Sarkka & Nummenmaa 2009), whose one-pass form
//   E|e|^2 + sigma_now^2 t leans on the current value and converged from the 1 mm start only
//   as a power of the samples (0.19 mm after 400 samples of a 0.115 mm log).
// - innovation: covariance matching on the prior innovation nu (Mehra 1972; Mohamed & Schwarz
//   1999): sigma_k^2 = E[|nu_k|^2 - sigma_now^2 tr(H~_k P- H~_k^T)] / 3, a difference of two
//   large terms where the prior is weak; it collapsed to its floor in 8 of the 12 experiment
//   runs (BENCHMARKS.md), so it is a comparison, not the default.
// The residual estimator counts the lag behind a changing force as noise (behind a 0.29 N force
// turning at 45 deg/s, 0.52 mm per coordinate for a log's 0.144; the gain fell and the lag grew).
// Force intensity (all): covariance matching on the update steps (Mohamed & Schwarz 1999) for
// a random walk Q = omega_F^2 dt I, seen through the whitened sensors H:
// omega_F^2 dt = E[|H dF|^2 + tr H (P+_k - P+_(k-1)) H^T] / tr H^T H, dF = F+ - F-, skipping
// the samples where the innovation gate widened the prior (a jump is not a walk).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

struct NoiseEvidence;

class NoiseLearner {
 public:
  /// Weights of the start values (ObserverOptions::kStartPositionNoise, kStartOmegaF), in
  /// samples: the tracker noise's is small, the first samples of a log replace it.
  static constexpr double kPositionPriorSamples = 0.1;
  static constexpr double kProcessPriorSamples = 3.0;
  /// Smallest learned values, as fractions of the start values: a noise-free log or a constant
  /// force still leaves the filter a scale to weigh by and a walk to follow.
  static constexpr double kPositionFloor = 1e-3;
  static constexpr double kOmegaFloor = 0.05;
  /// The force intensity learns from this sample on: before, P+ falls from the wide initial
  /// prior, and the statistic's P+ - P+_before term is that fall, not a walk (behind a turning
  /// force it took omega_F to its floor by sample 10, and the lag that followed was learned as
  /// tracker noise: 21 % force error, 5 % without those samples).
  static constexpr long kWalkSettle = 10;

  NoiseLearner() = default;
  NoiseLearner(const ObserverOptions& options, int sensors) : opt_(options), ns_(sensors) { reset(); }

  void reset() {
    const double s0 = opt_.position_noise_or_start(), w0 = opt_.omega_F_or_start();
    count_pos_ = Eigen::VectorXd::Constant(ns_, 3 * kPositionPriorSamples);
    sum_pos_ = count_pos_ * (s0 * s0);
    count_out_ = Eigen::VectorXd::Zero(ns_);
    sum_out_ = Eigen::VectorXd::Zero(ns_);
    sigma_ = Eigen::VectorXd::Constant(ns_, s0);
    count_q_ = kProcessPriorSamples;
    sum_q_ = kProcessPriorSamples * w0 * w0;
    omega_ = w0;
  }

  bool learns_positions() const { return !(opt_.position_noise > 0.0); }
  bool learns_process() const { return !(opt_.omega_F > 0.0); }
  bool uses_innovations() const { return opt_.noise_learning == NoiseLearning::Innovation; }
  bool uses_differences() const { return opt_.noise_learning == NoiseLearning::Differences; }

  /// Tracker noise per sensor (m, per coordinate) for this sample.
  const Eigen::VectorXd& position_noise() const { return sigma_; }
  /// Random-walk intensity (N/sqrt(s)) for this sample's prediction.
  double omega_F() const { return omega_; }

  /// One sample's evidence on the tracker noise, per sensor: `squared` (m^2) has expectation
  /// sigma_k^2 `coordinates` (residual: |e_k|^2 over 3 - t_k; innovation: |nu_k|^2 - sigma_now^2
  /// t-_k over 3).
  void observe_positions(const Eigen::VectorXd& squared, const Eigen::VectorXd& coordinates) {
    if (!learns_positions() || squared.size() != ns_ || coordinates.size() != ns_) return;
    const double keep = forgetting(), s0 = opt_.position_noise_or_start();
    for (int k = 0; k < ns_; ++k) {
      if (!std::isfinite(squared(k)) || !std::isfinite(coordinates(k))) continue;
      count_pos_(k) = keep * count_pos_(k) + std::max(0.0, coordinates(k));
      sum_pos_(k) = keep * sum_pos_(k) + squared(k);
      sigma_(k) = std::sqrt(std::max(sum_pos_(k) / count_pos_(k), kPositionFloor * kPositionFloor * s0 * s0));
    }
  }

  /// With noise_learning = "differences", the post-fit residual outside what the loads explain
  /// (ResidualOutOfSpace): `squared` (m^2) of expectation sigma_k^2 `coordinates`, the noise
  /// and a model's misfit. The learned noise is the larger of this and the differences' where it
  /// has held at least one coordinate over the window.
  void observe_out_of_space(const Eigen::VectorXd& squared, const Eigen::VectorXd& coordinates) {
    if (!learns_positions() || squared.size() != ns_ || coordinates.size() != ns_) return;
    const double keep = forgetting(), s0 = opt_.position_noise_or_start();
    for (int k = 0; k < ns_; ++k) {
      if (!std::isfinite(squared(k)) || !std::isfinite(coordinates(k))) continue;
      count_out_(k) = keep * count_out_(k) + std::max(0.0, coordinates(k));
      sum_out_(k) = keep * sum_out_(k) + squared(k);
    }
    for (int k = 0; k < ns_; ++k) {
      const double diff = sum_pos_(k) / count_pos_(k);
      const double out = count_out_(k) >= 1.0 ? sum_out_(k) / count_out_(k) : 0.0;
      sigma_(k) = std::sqrt(std::max({diff, out, kPositionFloor * kPositionFloor * s0 * s0}));
    }
  }

  /// One update's evidence (NoiseEvidence), after `dt` s.
  void observe(const NoiseEvidence& e, double dt);

  /// One sample's evidence on the force walk: a statistic whose expectation is omega_F^2 dt
  /// `components` (N^2), after `dt` s.
  void observe_process(double statistic, int components, double dt) {
    if (!learns_process() || !(dt > 0.0) || components <= 0 || !std::isfinite(statistic)) return;
    const double keep = forgetting(), w0 = opt_.omega_F_or_start();
    count_q_ = keep * count_q_ + 1.0;
    sum_q_ = keep * sum_q_ + statistic / (components * dt);
    omega_ = std::sqrt(std::max(sum_q_ / count_q_, kOmegaFloor * kOmegaFloor * w0 * w0));
  }

 private:
  double forgetting() const { return 1.0 - 1.0 / std::max(1.0, opt_.noise_window); }

  ObserverOptions opt_;
  int ns_ = 0;
  Eigen::VectorXd count_pos_, sum_pos_, sigma_, count_out_, sum_out_;
  double count_q_ = 0.0, sum_q_ = 0.0, omega_ = 0.0;
};

/// What one iekf update saw of the noise levels (NoiseLearner's evidence), handed on once the
/// sample's estimate is final.
struct NoiseEvidence {
  Eigen::VectorXd squared, coordinates;          // per sensor, NoiseLearner::observe_positions
  Eigen::VectorXd out_squared, out_coordinates;  // per sensor, NoiseLearner::observe_out_of_space
  double process = 0.0;                          // (|H dF|^2 + <H^T H, P+ - P+_before>) / tr H^T H, N^2
  bool positions = false, walk = false;

  /// Per sensor, sigma_k^2 |r_k|^2 (m^2) of the whitened position rows of r.
  static Eigen::VectorXd per_sensor_squares(const Eigen::VectorXd& r, const Eigen::VectorXd& sigma) {
    Eigen::VectorXd out(sigma.size());
    for (Eigen::Index k = 0; k < sigma.size(); ++k) out(k) = sigma(k) * sigma(k) * r.segment<3>(3 * k).squaredNorm();
    return out;
  }
  /// The force walk seen through the sensors at one update (H whitened; tr(H P H^T) =
  /// <H^T H, P>, no cubic product): (|H dF|^2 + <H^T H, P+ - P+_before>) / tr H^T H over the
  /// first `forces` load states (3 NF: not the located forces' arc lengths), N^2 (negative
  /// where the update shrank P more than it moved); NaN where the sensors see none of them.
  static double walk_seen(const ReducedLinearisation& lin, const Eigen::VectorXd& dx, const Eigen::MatrixXd& P,
                          const Eigen::MatrixXd& P_before, Eigen::Index forces) {
    const Eigen::Index f = forces;
    const double seen = lin.HtH.topLeftCorner(f, f).trace();
    if (!(seen > 0.0)) return std::numeric_limits<double>::quiet_NaN();
    return ((lin.H.leftCols(f) * dx.head(f)).squaredNorm() +
            lin.HtH.topLeftCorner(f, f).cwiseProduct(P.topLeftCorner(f, f) - P_before.topLeftCorner(f, f)).sum()) /
           seen;
  }
  /// Per sensor, tr(H~_k P H~_k^T) (whitened) for the force covariance block P (3 NF).
  static Eigen::VectorXd spread(const ReducedLinearisation& lin, int sensors, const Eigen::MatrixXd& P) {
    const auto H = lin.H.topRows(3 * sensors);
    const Eigen::MatrixXd HP = H * P;
    Eigen::VectorXd out(sensors);
    for (int k = 0; k < sensors; ++k) out(k) = HP.middleRows<3>(3 * k).cwiseProduct(H.middleRows<3>(3 * k)).sum();
    return out;
  }
};

inline void NoiseLearner::observe(const NoiseEvidence& e, double dt) {
  if (e.positions) observe_positions(e.squared, e.coordinates);
  if (e.out_squared.size() == ns_) observe_out_of_space(e.out_squared, e.out_coordinates);
  if (e.walk) observe_process(e.process, 1, dt);
}

/// NoiseEvidence::spread kept with the tangents it was made from, for at most max_age samples
/// (a cubic product; between, P+ moves little).
struct SensorSpread {
  Eigen::VectorXd t;
  long tangents = -1, sample = -1;

  const Eigen::VectorXd& at(const ReducedLinearisation& lin, int sensors, const Eigen::MatrixXd& P, long at_sample,
                            long max_age) {
    if (tangents != lin.id || at_sample - sample >= max_age || t.size() != sensors) {
      t = NoiseEvidence::spread(lin, sensors, P);
      tangents = lin.id;
      sample = at_sample;
    }
    return t;
  }
};

}  // namespace ctrforce
