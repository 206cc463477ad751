// ctrforce — the iekf's process model: the paper's Wiener forces (eq. 11-12, dF = omega_F dW),
// optionally with force-rate states (constant velocity, rate noise force_rate_noise).
#pragma once

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"

namespace ctrforce {

/// The prediction over dt (s) of the state x = [F (f); dF/dt (f) with rates, or anything
/// without] and its
/// covariance P, at force intensity omega_F (N/sqrt(s)) and rate noise (N/s^1.5; 0: no rates).
inline void propagate_forces(Eigen::VectorXd& x, Eigen::MatrixXd& P, Eigen::Index f, double omega_F, double rate_noise,
                             double dt) {
  const double q = omega_F * omega_F * dt;
  if (!(rate_noise > 0.0)) {
    P.diagonal().head(f).array() += q;  // the rest (located forces' arc lengths) walks on its own
    return;
  }
  x.head(f) += dt * x.tail(f);
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(2 * f, 2 * f);
  Phi.topRightCorner(f, f).diagonal().setConstant(dt);
  P = (Phi * P * Phi.transpose()).eval();
  const double r = rate_noise * rate_noise;
  P.topLeftCorner(f, f).diagonal().array() += q + r * dt * dt * dt / 3;
  P.topRightCorner(f, f).diagonal().array() += r * dt * dt / 2;
  P.bottomLeftCorner(f, f).diagonal().array() += r * dt * dt / 2;
  P.bottomRightCorner(f, f).diagonal().array() += r * dt;
}

}  // namespace ctrforce
