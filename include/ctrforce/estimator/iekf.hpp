// ctrforce — the iterated extended Kalman estimator on the KPCS model: the paper's Wiener
// forces (eq. 11-12, dF = omega_F dW) as the process model, optionally with force-rate states
// (constant velocity), the sensor positions with noise position_noise as measurements, and per
// sample Gauss-Newton on the MAP cost
//   |x - x_prior|^2_{P_prior^-1} + |y - Y(F, tau0(F))|^2 / sigma^2
// to convergence. The proximal torsions are not a state: every iterate solves tau_L = 0
// (Newton on tau0 folded into the same step by eliminating d tau0 with the analytic PCS
// tangents, pcs/tangent.hpp). Steps that find no equilibrium or raise the cost are shortened.
// The posterior covariance is the inverse of the information matrix at the final iterate.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/estimator/method.hpp"
#include "ctrforce/estimator/pcs_tracker.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

class IteratedKalman final : public EstimationMethod {
 public:
  /// Step shortenings (x 1/4 each) before an iteration gives up and keeps its iterate.
  static constexpr int kMaxShortenings = 6;
  /// Largest factor the innovation gate scales the prior covariance by.
  static constexpr double kMaxPriorScale = 1e6;
  /// Fixed-point iterations above which the next linearisation refreshes the chord.
  static constexpr int kChordIterations = 3;
  /// Fixed-point tolerance as a fraction of position_noise.
  static constexpr double kFixedPointFraction = 1e-4;
  /// Cost increase still accepted (the cost is chi-square-like, O(measurements); this is far
  /// below its spread and above the fixed point's rounding at kFixedPointFraction).
  static constexpr double kCostSlack = 1e-3;
  /// Samples a set of tangents is reused for at most (the step check refreshes it sooner).
  static constexpr long kMaxTangentAge = 20;

  IteratedKalman(const ObserverOptions& options, int forces, int tubes, int sensors)
      : opt_(options), nf_(forces), n_(tubes), ns_(sensors), rates_(options.force_rate_noise > 0.0) {}

  Eigen::Matrix3Xd forces() const override { return Eigen::Map<const Eigen::Matrix3Xd>(x_.data(), 3, nf_); }
  Eigen::VectorXd tau0() const override { return tau0_; }
  double force_diffusion(const PcsState&) const override { return opt_.omega_F; }
  const ForceUncertainty* uncertainty() const override { return &u_; }

  void start(PcsTracker& tracker, const Actuation& q, long) override {
    const int m = state_size();
    x_ = Eigen::VectorXd::Zero(m);
    tau0_ = Eigen::VectorXd::Zero(n_);
    tracker.model().solve(q, Eigen::Matrix3Xd::Zero(3, nf_), tau0_, false);
    P_ = Eigen::MatrixXd::Identity(m, m) * (opt_.initial_force_std * opt_.initial_force_std);
    u_.weakest_direction = Eigen::VectorXd::Unit(3 * nf_, 0);
    last_ = Linear{};
    points_.clear();
  }

  PcsState predict(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q) override {
    propagate(dt);
    u_.covariance = P_.topLeftCorner(3 * nf_, 3 * nf_);
    u_.linearisations = 0;
    u_.evaluations = 1;
    return evaluate(tracker, where, q, x_, tau0_);
  }

  PcsState update(PcsTracker& tracker, const SampleId& where, double dt, const Actuation& q,
                  const Eigen::Matrix3Xd& measured) override {
    const Eigen::VectorXd x_before = x_;
    const Eigen::MatrixXd P_before = P_;
    propagate(dt);
    const Eigen::VectorXd x_prior = x_;
    bool converged = false;
    const Eigen::Map<const Eigen::VectorXd> y(measured.data(), 3 * ns_);
    const double w = 1.0 / (opt_.position_noise * opt_.position_noise);

    Eigen::VectorXd x = x_prior, tau = tau0_;
    PcsState st;
    // Warm start for the new actuation: the force points continue their last motion (the
    // tangents have no derivative in beta; a smooth path makes this second order).
    if (points_.size() == 2 && points_[1].cols() == nf_) tracker.set_force_point_guess(2 * points_[1] - points_[0]);
    try {
      st = evaluate(tracker, where, q, x, tau);
    } catch (const ConvergenceError&) {  // no equilibrium at the prior: hold the last estimate
      x_ = x_before;
      P_ = P_before;
      throw;
    }
    u_.linearisations = 0;
    u_.evaluations = 1;
    refresh_chord(tracker, q, x, tau, st);
    // The forces and q move little per sample: the last sample's tangents predict this one's
    // step, and the step's check below re-linearises when they no longer do.
    const bool fresh = last_.sample < 0 || where.sample - last_.sample >= kMaxTangentAge;
    Linear lin = fresh ? linearise(tracker, q, x, tau, st) : reuse(last_, st);
    if (fresh) lin.sample = where.sample;
    innovation_statistics(lin, y);
    const Eigen::LLT<Eigen::MatrixXd> prior(P_);
    if (prior.info() != Eigen::Success)
      throw ConvergenceError(where.describe() + ": prior covariance lost definiteness", 0, 0);
    const Eigen::MatrixXd P_inv = prior.solve(Eigen::MatrixXd::Identity(P_.rows(), P_.cols()));
    auto cost = [&](const Eigen::VectorXd& xs, const PcsState& s) {
      const Eigen::VectorXd d = xs - x_prior;
      const Eigen::VectorXd r = y - Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 3 * ns_);
      const double torsion = s.tau_L.squaredNorm() / (opt_.torsion_scale * opt_.torsion_scale);
      return d.dot(P_inv * d) + w * r.squaredNorm() + torsion;
    };
    double J = cost(x, st);
    const int f = 3 * nf_;
    for (int it = 0; it < opt_.iterations; ++it) {
      // IEKF step (information form): x+ = x_prior + A^-1 H^T R^-1 (y - Y~ - H (x_prior - x)).
      Eigen::MatrixXd A = P_inv;
      A.topLeftCorner(f, f).noalias() += w * lin.H.transpose() * lin.H;
      const Eigen::LLT<Eigen::MatrixXd> info(A);
      Eigen::VectorXd b = P_inv * (x_prior - x);
      b.head(f).noalias() += w * lin.H.transpose() * (y - lin.Y - lin.H * (x_prior - x).head(f));
      const Eigen::VectorXd dx = info.solve(b) + (x_prior - x);
      bool accepted = false;
      double lambda = 4.0;
      for (int shorten = 0; shorten <= kMaxShortenings && !accepted; ++shorten) {
        lambda *= 0.25;
        const Eigen::VectorXd xt = x + lambda * dx;
        const Eigen::VectorXd taut = tau - lambda * (lin.torsion_offset + lin.torsion_gain * dx.head(f));
        PcsState trial;
        const Eigen::Matrix3Xd guess = tracker.force_point_guess();
        ++u_.evaluations;
        try {
          tracker.predict({}, (xt - x).head(f), taut - tau);
          trial = evaluate(tracker, where, q, xt, taut);
        } catch (const ConvergenceError&) {
          tracker.set_force_point_guess(guess);
          continue;
        }
        refresh_chord(tracker, q, xt, taut, trial);
        const double Jt = cost(xt, trial);
        if (!(Jt <= J + kCostSlack)) continue;
        accepted = true;
        // How well the linear model predicted the new point: when it did, a further
        // Gauss-Newton step would be negligible (converged without another linearisation).
        const Eigen::VectorXd predicted = lin.Y + lin.H * (xt - x).head(f);
        const double mismatch =
            std::max(std::sqrt(w) * (Eigen::Map<const Eigen::VectorXd>(trial.sensor_points.data(), 3 * ns_) - predicted)
                                        .lpNorm<Eigen::Infinity>(),
                     trial.tau_L.lpNorm<Eigen::Infinity>() / opt_.torsion_scale);
        x = xt;
        tau = taut;
        st = trial;
        J = Jt;
        converged = lambda == 1.0 && mismatch < opt_.iteration_tolerance;
      }
      if (!accepted || converged) break;
      lin = linearise(tracker, q, x, tau, st);
      lin.sample = where.sample;
    }
    last_ = lin;
    if (points_.size() == 2) points_.erase(points_.begin());
    points_.push_back(st.force_points);
    // Posterior at the final linearisation.
    Eigen::MatrixXd A = P_inv;
    A.topLeftCorner(f, f).noalias() += w * lin.H.transpose() * lin.H;
    P_ = A.llt().solve(Eigen::MatrixXd::Identity(A.rows(), A.cols()));
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    x_ = x;
    tau0_ = tau;
    u_.covariance = P_.topLeftCorner(3 * nf_, 3 * nf_);
    identifiability(lin.H * std::sqrt(w));
    return st;
  }

 private:
  /// The reduced linear model at one iterate: sensor positions Y~ after the torsion Newton
  /// step and their derivative H w.r.t. the forces with tau_L = 0 held.
  struct Linear {
    Eigen::MatrixXd H;               // (3 NS, 3 NF)
    Eigen::VectorXd Y;               // (3 NS)
    Eigen::VectorXd torsion_offset;  // J_tt^-1 tau_L (n)
    Eigen::MatrixXd torsion_gain;    // J_tt^-1 J_tF (n, 3 NF)
    Eigen::PartialPivLU<Eigen::MatrixXd> Jtt;
    Eigen::MatrixXd JYt;  // (3 NS, n)
    long sample = -1;     // where the tangents were taken
  };

  /// A fresh fixed-point chord when the last evaluation needed many iterations.
  static void refresh_chord(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x,
                            const Eigen::VectorXd& tau, const PcsState& st) {
    if (tracker.has_chord() && tracker.last_iterations() <= kChordIterations) return;
    const int nf = static_cast<int>(st.force_points.cols());
    const Eigen::MatrixXd chord =
        tracker.model().fixed_point_chord(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf), tau, st.force_points);
    if (chord.size() && chord.allFinite()) tracker.set_chord(chord);
  }

  /// The last tangents applied to a new evaluation: only Y~ and the torsion offset change.
  Linear reuse(const Linear& last, const PcsState& st) const {
    Linear lin = last;
    lin.torsion_offset = last.Jtt.solve(st.tau_L);
    lin.Y = Eigen::Map<const Eigen::VectorXd>(st.sensor_points.data(), 3 * ns_) - last.JYt * lin.torsion_offset;
    return lin;
  }

  int state_size() const { return (rates_ ? 6 : 3) * nf_; }

  void propagate(double dt) {
    const int f = 3 * nf_;
    const double q = opt_.omega_F * opt_.omega_F * dt;
    if (!rates_) {
      P_.diagonal().array() += q;
      return;
    }
    x_.head(f) += dt * x_.tail(f);
    Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(2 * f, 2 * f);
    Phi.topRightCorner(f, f).diagonal().setConstant(dt);
    P_ = (Phi * P_ * Phi.transpose()).eval();
    const double r = opt_.force_rate_noise * opt_.force_rate_noise;
    P_.topLeftCorner(f, f).diagonal().array() += q + r * dt * dt * dt / 3;
    P_.topRightCorner(f, f).diagonal().array() += r * dt * dt / 2;
    P_.bottomLeftCorner(f, f).diagonal().array() += r * dt * dt / 2;
    P_.bottomRightCorner(f, f).diagonal().array() += r * dt;
  }

  PcsState evaluate(PcsTracker& tracker, const SampleId& where, const Actuation& q, const Eigen::VectorXd& x,
                    const Eigen::VectorXd& tau) const {
    // The fixed point far below the tracker noise, not at machine precision: sweeps are the cost.
    const double tol =
        std::max(tracker.model().options().fixed_point_tolerance, kFixedPointFraction * opt_.position_noise);
    return tracker.evaluate(q, Eigen::Map<const Eigen::Matrix3Xd>(x.data(), 3, nf_), tau, where, tol);
  }

  Linear linearise(PcsTracker& tracker, const Actuation& q, const Eigen::VectorXd& x, const Eigen::VectorXd& tau,
                   const PcsState& st) {
    ++u_.linearisations;
    const Eigen::Map<const Eigen::Matrix3Xd> F(x.data(), 3, nf_);
    const pcs::Tangents t = tracker.model().tangents(q, F, tau, st.force_points);
    const int f = 3 * nf_;
    Linear lin;
    lin.Jtt.compute(t.tau_L.middleCols(f, n_));
    lin.JYt = t.sensors.middleCols(f, n_);
    lin.torsion_gain = lin.Jtt.solve(t.tau_L.leftCols(f));
    lin.torsion_offset = lin.Jtt.solve(st.tau_L);
    lin.H = t.sensors.leftCols(f) - lin.JYt * lin.torsion_gain;
    lin.Y = Eigen::Map<const Eigen::VectorXd>(st.sensor_points.data(), 3 * ns_) - lin.JYt * lin.torsion_offset;
    tracker.set_prediction(t.force_points.leftCols(f), t.force_points.middleCols(f, n_));
    return lin;
  }

  /// Normalised innovation squared per measurement at the prior, nu^T S^-1 nu / (3 NS). Above
  /// innovation_gate the random-walk prior is too confident for what happened (a contact onset
  /// or release): its covariance is scaled up until the innovation is plausible (NIS = 1), so
  /// the update follows the jump at once instead of a Kalman lag.
  void innovation_statistics(const Linear& lin, const Eigen::Ref<const Eigen::VectorXd>& y) {
    const int f = 3 * nf_;
    const Eigen::MatrixXd HPH = lin.H * P_.topLeftCorner(f, f) * lin.H.transpose();
    const Eigen::VectorXd nu = y - lin.Y;
    auto nis = [&](double scale) {
      Eigen::MatrixXd S = scale * HPH;
      S.diagonal().array() += opt_.position_noise * opt_.position_noise;
      return nu.dot(S.llt().solve(nu)) / static_cast<double>(3 * ns_);
    };
    u_.normalized_innovation = nis(1.0);
    if (!(opt_.innovation_gate > 0.0) || !(u_.normalized_innovation > opt_.innovation_gate)) return;
    double scale = 1.0, value = u_.normalized_innovation;
    for (int k = 0; k < 4 && value > 1.0 && scale < kMaxPriorScale; ++k) {
      scale = std::min(scale * value, kMaxPriorScale);
      value = nis(scale);
    }
    P_ *= scale;
  }

  /// Smallest singular value of the whitened force Jacobian and its right singular vector
  /// (inverse iteration on H^T H, warm-started from the last sample's direction).
  void identifiability(const Eigen::MatrixXd& Hw) {
    const Eigen::MatrixXd M = Hw.transpose() * Hw;
    if (M.rows() <= 6) {
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
      u_.weakest_singular_value = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
      u_.weakest_direction = es.eigenvectors().col(0);
      return;
    }
    const double shift = 1e-12 * std::max(1e-300, M.diagonal().maxCoeff());
    Eigen::MatrixXd Ms = M;
    Ms.diagonal().array() += shift;
    const Eigen::LLT<Eigen::MatrixXd> llt(Ms);
    Eigen::VectorXd v = u_.weakest_direction.size() == M.rows() ? u_.weakest_direction
                                                                : Eigen::VectorXd(Eigen::VectorXd::Ones(M.rows()));
    for (int k = 0; k < 4; ++k) v = llt.solve(v).normalized();
    u_.weakest_singular_value = std::sqrt(std::max(0.0, v.dot(M * v)));
    u_.weakest_direction = v;
  }

  ObserverOptions opt_;
  int nf_ = 0, n_ = 0, ns_ = 0;
  bool rates_ = false;
  Eigen::VectorXd x_, tau0_;  // x = [F (3 NF); dF/dt (3 NF, with rates)]
  Eigen::MatrixXd P_;
  ForceUncertainty u_;
  Linear last_;                           // tangents of the last linearisation, reused while they predict well
  std::vector<Eigen::Matrix3Xd> points_;  // converged force points of the last two samples
};

}  // namespace ctrforce
