// ctrforce — the error bars' allowance for an uncertain robot model (issue 25): the forces an
// estimator fits absorb an error of the robot's parameters (a tube's precurvature or stiffness
// a few per cent off its datasheet) as a bias that no averaging over samples removes and that
// the Kalman covariance, which knows tracker noise and the random walk only, does not hold.
// Schmidt's consider analysis: with the parameters theta uncertain but not estimated, the
// persistent part of the fit's error is G dtheta with
//   G = (H^T H + W)^-1 H^T dh~/dtheta
// (H the whitened force Jacobian with the torsion solve eliminated, W the force prior's weight
// at this sample: a persistent offset of the predictions enters every sample alike, so the
// random walk's prior drops out and the fit is the per-sample least squares), and the
// reported covariance is P + G Sigma_theta G^T.
//
// dh~/dtheta by forward differences of the PCS prediction over perturbed robots at the current
// forces and torsions, the perturbed distal torsions taken to zero through the nominal tangents
// (one Newton step of the torsion solve). The parameters are each tube's precurvature (curved
// tubes) and its stiffness (E and G together), relative: Sigma_theta = s^2 (1/2 I + 1/2 1 1^T)
// per kind, half shared by the tubes (one material, one heat-setting process) and half each
// tube's own.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/pcs/model.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

/// The allowance's covariance, the sample it was made at and the tracker noise it was made
/// with (kept between recomputations).
struct ModelErrorCache {
  /// The allowance is made again where a sensor's noise has moved by this factor. G weighs the
  /// sensors' information H^T H against the force prior W, and H is whitened by the noise: made
  /// at the 1 mm start of a learned noise, the prior held the weak directions that the fit at
  /// the log's 0.1 mm lets the model error move, and the allowance was a tenth of the bias.
  static constexpr double kNoiseMove = 1.25;

  Eigen::MatrixXd covariance;
  long sample = -1;
  Eigen::VectorXd noise;  // m, per sensor

  /// Whether the allowance is to be made again at `now` for f load states: after `age`
  /// samples, at a jump of the forces, or where the whitening has moved.
  bool stale(long now, long age, const Eigen::VectorXd& noise_now, bool jump, Eigen::Index f) const {
    if (now - sample >= age || jump || covariance.rows() != f || noise.size() != noise_now.size()) return true;
    const Eigen::ArrayXd ratio = noise_now.array() / noise.array();
    return !(ratio.maxCoeff() <= kNoiseMove && ratio.minCoeff() >= 1.0 / kNoiseMove);
  }
  /// The f x f top-left block of P plus the allowance (where it was made for f states).
  Eigen::MatrixXd added_to(const Eigen::MatrixXd& P, Eigen::Index f) const {
    Eigen::MatrixXd out = P.topLeftCorner(f, f);
    if (covariance.rows() == f) out += covariance;
    return out;
  }
};

class ModelError {
 public:
  /// Relative step of the finite differences (the response to a few per cent is linear to
  /// about this fraction; far above the fixed point's tolerance).
  static constexpr double kStep = 1e-2;
  /// Share of a kind's variance common to all tubes.
  static constexpr double kShared = 0.5;

  ModelError() = default;
  /// `relative_std`: 1-sigma of each parameter as a fraction of its value; 0: none.
  ModelError(const PcsModel& nominal, double relative_std);

  bool active() const { return !models_.empty(); }

  /// The uncertain parameters: "precurvature_i" / "stiffness_i" (tube i from 1), in the
  /// order of sensitivity()'s columns.
  const std::vector<std::string>& parameters() const { return names_; }

  /// G (3 NF, parameters): the change of the fitted forces (N) per relative change of each
  /// parameter, at the converged evaluation `st` of (q, F, tau0), for the linearisation `lin`
  /// and the prior weight `W` of this sample; the fixed points from the nominal model's
  /// `chord` (or none) to `tolerance` (m). Throws ConvergenceError where a perturbed robot
  /// has no equilibrium near this one. `force_fractions`: where the forces are (located
  /// forces; null: the nominal model's locations), and G has a row per load state of `lin`.
  Eigen::MatrixXd sensitivity(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                              const PcsState& st, const WhitenedResidual& residual, const ReducedLinearisation& lin,
                              const Eigen::MatrixXd& W, const Eigen::MatrixXd* chord, double tolerance,
                              const std::vector<double>* force_fractions = nullptr) const;

  /// G Sigma_theta G^T (3 NF, 3 NF), N^2.
  Eigen::MatrixXd covariance(const Eigen::MatrixXd& G) const { return G * sigma_ * G.transpose(); }

 private:
  /// The reduced residual (the torsion step through the nominal tangents) at `st`.
  static Eigen::VectorXd reduced(const PcsState& st, const WhitenedResidual& residual,
                                 const ReducedLinearisation& lin) {
    return residual.at(st) + lin.JYt * lin.Jtt.solve(st.tau_L);
  }

  std::vector<PcsModel> models_;  // one perturbed robot per parameter
  std::vector<std::string> names_;
  Eigen::MatrixXd sigma_;  // Sigma_theta, relative units
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF)
CTRFORCE_INLINE ModelError::ModelError(const PcsModel& nominal, double relative_std) {
  if (!(relative_std > 0.0)) return;
  const Robot& robot = nominal.robot();
  std::vector<int> kind;  // 0: precurvature, 1: stiffness
  auto add = [&](const Robot& r, int k, int tube) {
    models_.push_back(nominal.with_robot(r));
    kind.push_back(k);
    names_.push_back((k == 0 ? "precurvature_" : "stiffness_") + std::to_string(tube + 1));
  };
  for (int i = 0; i < robot.tube_count(); ++i) {
    if (robot.tubes[i].precurvature != 0.0) {
      Robot r = robot;
      r.tubes[i].precurvature *= 1.0 + kStep;
      add(r, 0, i);
    }
    Robot r = robot;
    r.tubes[i].youngs_modulus *= 1.0 + kStep;
    r.tubes[i].shear_modulus *= 1.0 + kStep;
    add(r, 1, i);
  }
  const int p = static_cast<int>(kind.size());
  sigma_.setZero(p, p);
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      if (kind[a] == kind[b]) sigma_(a, b) = relative_std * relative_std * (a == b ? 1.0 : kShared);
}

CTRFORCE_INLINE Eigen::MatrixXd ModelError::sensitivity(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                        const Eigen::VectorXd& tau0, const PcsState& st,
                                                        const WhitenedResidual& residual,
                                                        const ReducedLinearisation& lin, const Eigen::MatrixXd& W,
                                                        const Eigen::MatrixXd* chord, double tolerance,
                                                        const std::vector<double>* force_fractions) const {
  const int f = static_cast<int>(lin.H.cols()), p = static_cast<int>(models_.size());
  const Eigen::VectorXd r0 = reduced(st, residual, lin);
  Eigen::MatrixXd D(r0.size(), p);  // d r~ / d theta (relative) = -d h~ / d theta: H G = D
  for (int j = 0; j < p; ++j) {
    const PcsState sj = force_fractions ? models_[j]
                                              .with_force_fractions(*force_fractions)
                                              .evaluate(q, F, tau0, &st.force_points, false, chord, tolerance)
                                        : models_[j].evaluate(q, F, tau0, &st.force_points, false, chord, tolerance);
    if (!sj.converged) throw ConvergenceError("model error: no equilibrium of a perturbed robot", 0, 0);
    D.col(j) = (reduced(sj, residual, lin) - r0) / kStep;
  }
  Eigen::MatrixXd A = lin.HtH + W;
  const solver::SpdFactor factor(A);
  if (!factor.ok()) return Eigen::MatrixXd::Zero(f, p);  // no persistent fit to perturb
  const Eigen::MatrixXd HtD = lin.H.transpose() * D;
  Eigen::MatrixXd G(f, p);
  for (int j = 0; j < p; ++j) G.col(j) = factor.solve(HtD.col(j));
  return G;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_IEKF

}  // namespace ctrforce
