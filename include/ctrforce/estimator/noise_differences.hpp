// ctrforce — the tracker noise's evidence from the measurements' own second differences
// (noise_learning = "differences"), independent of how well the filter follows the forces.
//
// Per sensor, the step of the measured position less the step the actuation alone made,
//   delta_t = (y_t - y_t-1) - (h(x_t-1, q_t) - h(x_t-1, q_t-1)),
// holds the force's step H dF_t plus n_t - n_t-1 (h(x_t-1, q_t) is the iekf's prior prediction,
// h(x_t-1, q_t-1) the last posterior's). Its difference d_t = delta_t - delta_t-1 holds
// H (dF_t - dF_t-1), nearly zero behind a smooth force (a held one, a turning one), plus
// n_t - 2 n_t-1 + n_t-2, of variance 6 sigma^2 per coordinate: E|d_k|^2 = 18 sigma_k^2 when the
// force is smooth at the sample rate. The post-fit residuals instead count the filter's lag
// behind a changing force as noise (behind a 0.29 N force turning at 45 deg/s, a noise-free log
// taught 0.55 mm; the smaller gain then made the lag larger).
// A jump (the innovation gate fired) or a dropout restarts the differences; a difference beyond
// kClip times its expectation under the current noise (a snap, a force step the gate let through)
// counts as kClip times: Gaussian noise gets there with a probability of 1e-10.
#pragma once

#include <cmath>

#include <Eigen/Dense>

#include "ctrforce/estimator/reduced_linearisation.hpp"

namespace ctrforce {

class NoiseDifferences {
 public:
  /// E|d_k|^2 / sigma_k^2: three coordinates of n_t - 2 n_t-1 + n_t-2.
  static constexpr double kCoordinates = 18.0;
  static constexpr double kClip = 16.0;

  void reset() { valid_ = 0; }

  /// One sample: the measured positions y (3, NS; non-finite: a dropout), the prior's predicted
  /// positions (the last forces at this actuation) and the posterior's; `jump`: the gate fired;
  /// `sigma` (NS): the current noise per coordinate, m. Returns true and sets `squared` (NS) to
  /// |d_k|^2 (clipped) when two earlier steps are known.
  bool observe(const Eigen::Matrix3Xd& y, const Eigen::Matrix3Xd& prior, const Eigen::Matrix3Xd& posterior, bool jump,
               const Eigen::VectorXd& sigma, Eigen::VectorXd& squared) {
    const bool finite = y.allFinite() && prior.allFinite() && posterior.allFinite();
    const bool same = y_.cols() == y.cols() && post_.cols() == y.cols();
    bool out = false;
    if (finite && same && !jump && valid_ >= 1) {
      const Eigen::Matrix3Xd delta = (y - y_) - (prior - post_);
      if (valid_ >= 2) {
        squared =
            (delta - delta_).colwise().squaredNorm().transpose().cwiseMin(kClip * kCoordinates * sigma.cwiseAbs2());
        out = true;
      }
      delta_ = delta;
      valid_ = 2;
    } else {
      valid_ = finite ? 1 : 0;
    }
    y_ = y;
    post_ = posterior;
    return out;
  }

 private:
  Eigen::Matrix3Xd y_, post_, delta_;
  int valid_ = 0;  // 0: nothing kept; 1: the last sample; 2: and its step
};

/// The post-fit residual's part that no change of the loads could explain: per sensor,
/// |e_out,k|^2 and tr(P_out,kk), P_out the complement of the column space of the whitened H.
/// A model's misfit (a robot 5 % off seen by two sensors) lives there and is, for the filter, noise
/// to weigh by; the lag behind a changing force does not (it is H dF). Second differences miss a
/// misfit that does not change: on a noise-free log they taught 0.03 mm while the nominal robot
/// missed two sensors by far more, and the estimate stalled at a normalised innovation of 3e4.
class ResidualOutOfSpace {
 public:
  /// Relative size of a singular value of H below which its direction is not in the column space.
  static constexpr double kRank = 1e-10;

  /// `e`: the unwhitened residual rows (m, the rows of lin); sets squared (m^2) and coordinates
  /// (NS) of the position rows of its part outside the column space of lin.H.
  void observe(const ReducedLinearisation& lin, const Eigen::VectorXd& e, int sensors, Eigen::VectorXd& squared,
               Eigen::VectorXd& coordinates) {
    if (id_ != lin.id || U_.rows() != lin.H.rows()) basis(lin, sensors);
    const Eigen::VectorXd r = e.cwiseQuotient(lin.row_noise);
    const Eigen::VectorXd out = (r - U_ * (U_.transpose() * r)).cwiseProduct(lin.row_noise);
    squared.resize(sensors);
    for (int k = 0; k < sensors; ++k) squared(k) = out.segment<3>(3 * k).squaredNorm();
    coordinates = coordinates_;
  }

 private:
  void basis(const ReducedLinearisation& lin, int sensors) {
    Eigen::BDCSVD<Eigen::MatrixXd> svd(lin.H, Eigen::ComputeThinU);
    const Eigen::VectorXd& sv = svd.singularValues();
    Eigen::Index rank = 0;
    while (rank < sv.size() && sv(rank) > kRank * sv(0)) ++rank;
    U_ = svd.matrixU().leftCols(rank);
    coordinates_.resize(sensors);
    for (int k = 0; k < sensors; ++k) coordinates_(k) = 3.0 - U_.middleRows<3>(3 * k).squaredNorm();
    id_ = lin.id;
  }

  Eigen::MatrixXd U_;
  Eigen::VectorXd coordinates_;
  long id_ = -1;
};

}  // namespace ctrforce
