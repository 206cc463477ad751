// ctrforce — the KPCS stochastic model (paper eq. 11-16) and the switched observer (eq. 18,
// Theorem 3) that estimates contact forces and the shape from tracked backbone points.
//
// State x_u = [F; tau0] (forces at the force locations, world frame, N; proximal torsions,
// 1/m); q is measured. Measurements y = [tau_L; Y]: the pseudo-measurement tau_L = 0 and the
// sensor positions Y. Model (eq. 13-14): dF = Omega_F dW (Wiener forces, eq. 11-12),
// dtau0 = -gamma J_tautau^T Pi tau_L dt (Theorem 1). Linearised per mode (eq. 16):
//   A = [0, 0; Q J_tauF, Q J_tautau], Q = -gamma J_tautau^T Pi,   C = [J_tauF J_tautau; J_PF J_Ptau].
// Gain: L = W^-1 C^T from (A + theta I)^T W + W (A + theta I) = 2 C^T C (DESIGN §5), so
// eig(A - L C) <= -theta. Sampled eq. 18 with the nonlinear innovation y - h(x):
//   x+ = x + (I - dt (A - L C))^-1 dt [f(x) + L (y - h(x))]
// (linearly implicit Euler: A-stable, so any theta * dt is stable). Modes switch every dwell
// time (paper) or when the state leaves its linearisation neighbourhood (option).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/errors.hpp"
#include "ctrforce/lyapunov.hpp"
#include "ctrforce/pcs.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce {

enum class Switching { Dwell, State };

struct ObserverOptions {
  double gamma = 10.0;            ///< Theorem 1 gain, 1/s
  double pi = 1.0;                ///< Pi = pi I (positive definite)
  double omega_F = 1.0;           ///< eq. 12 diffusion scale (reported per sample)
  double theta = 20.0;            ///< decay rate of the estimation error, 1/s
  int dwell_samples = 40;         ///< re-linearise every dwell time (paper: 40 samples)
  Switching switching = Switching::State;
  /// State switching (the paper's suggested improvement, sec. 5.5; default): besides every
  /// dwell time, re-linearise as soon as any force component moved this far (N) from the
  /// mode's linearisation point, or the actuation by 0.2 (rad, m). Large load transients get
  /// fresh Jacobians when they need them; steady tracking keeps the dwell time's cost.
  double state_switch_force = 0.02;
  double position_noise = 1e-3;   ///< sensor position scale (m) weighting the measurements
  double torsion_scale = 0.1;     ///< tau_L pseudo-measurement scale (1/m)
  double force_scale = 0.01;      ///< force scale (N) for the state scaling
  double default_dt = 0.01;       ///< s, step used for the first sample (no previous time)
  /// Trust region: the largest change of any force component in one sample (N). Forces are
  /// quasi-static (assumption A6); this keeps weakly observable directions (equivalent force
  /// sets) from amplifying the innovation far outside the linearisation.
  double max_force_step = 0.05;
  /// Adaptive trust region: after each update the nonlinear model is re-evaluated at the same
  /// sample, and the achieved reduction of the innovation is compared with the linear
  /// prediction (ratio rho). A step that makes it worse is retried shorter; the radius grows
  /// (x2, up to max_force_step) after good steps that hit it and shrinks after poor ones.
  /// false: a fixed radius max_force_step (every step accepted).
  bool adaptive_force_step = true;
  /// Ridge prior on the forces (weight epsilon in scaled units, i.e. per force_scale against
  /// measurements per position_noise): pseudo-measurements F = 0 next to tau_L = 0 and the
  /// positions. Well-observed directions are biased by ~ (eps / sigma)^2 (0.2 % on the paper's tip force);
  /// directions the sensors barely see (equivalent force sets, paper sec. 5.5) stay bounded
  /// instead of drifting. The gain is designed for the augmented C, so eig(A - L C_aug) <=
  /// -theta holds exactly. 0 disables it (exact DESIGN §5 design on C).
  double force_regularization = 0.03;
  /// Levenberg-Marquardt damping of the force update (weight in the same scaled units): rows
  /// eps (F - F_hat) = 0, whose innovation is always zero, so it biases nothing. It turns the
  /// gain from the Gauss-Newton direction towards the gradient direction in the directions the
  /// sensors see weakly, where a linearisation far from the current load points the wrong way
  /// (large loads: the chord in sensor space from the unloaded to the loaded shape needs
  /// forces that do not exist on the way). Those directions then converge more slowly; the
  /// achieved rate is reported per mode (ObserverMode::max_real_eig_closed_loop, real C).
  /// It is scheduled on the innovation (Levenberg-Marquardt with mu ~ |residual|, which keeps
  /// the final convergence fast): each linearisation uses
  /// force_damping * min(1, |innovation|_inf / force_damping_innovation), the innovation in
  /// position_noise units at the previous sample. 0 disables it.
  double force_damping = 3.0;
  double force_damping_innovation = 10.0;

  void validate(const std::string& source = "observer options") const {
    auto pos = [&](const char* key, double v) {
      if (!(v > 0.0) || !std::isfinite(v)) {
        std::ostringstream os;
        os << source << ": " << key << " = " << v << " must be a finite number > 0";
        throw InputError(os.str());
      }
    };
    pos("gamma", gamma);
    pos("pi", pi);
    pos("omega_F", omega_F);
    pos("theta", theta);
    pos("state_switch_force", state_switch_force);
    pos("position_noise", position_noise);
    pos("torsion_scale", torsion_scale);
    pos("force_scale", force_scale);
    pos("default_dt", default_dt);
    pos("max_force_step", max_force_step);
    if (!(force_regularization >= 0.0) || !std::isfinite(force_regularization))
      throw InputError(source + ": force_regularization = " + Robot::num(force_regularization) + " must be >= 0");
    if (!(force_damping >= 0.0) || !std::isfinite(force_damping))
      throw InputError(source + ": force_damping = " + Robot::num(force_damping) + " must be >= 0");
    pos("force_damping_innovation", force_damping_innovation);
    if (dwell_samples < 1) throw InputError(source + ": dwell_samples = " + std::to_string(dwell_samples) + " must be >= 1");
  }
};

/// One linearisation point of the switched system, with its gain and Theorem 3 figures.
struct ObserverMode {
  int index = 0;
  long first_sample = 0;
  Eigen::VectorXd z_lin;          ///< scaled state at linearisation
  Eigen::VectorXd q_lin;
  Eigen::MatrixXd A, C, L;        ///< scaled coordinates; C includes the force-prior rows
  double theta = 0.0;             ///< theta used (raised above -min Re eig(A) when needed)
  double force_damping = 0.0;  ///< damping weight used by this mode (scheduled, see ObserverOptions)
  /// max Re eig(A - L C) of the design (C with every pseudo-measurement row): <= -theta.
  double max_real_eig_design = 0.0;
  /// max Re eig of the error dynamics the estimator actually has (the damping rows carry no
  /// information): equal to the design value without force_damping, else slower in the
  /// directions the sensors see weakly. Always < 0.
  double max_real_eig_closed_loop = 0.0;
  /// Theorem 3: the bound a_11 + k a_21 < rhs must hold, with k = ||L^T W|| / lambda_max(W)
  /// and rhs = 0.5 + theta lambda_min(W) / lambda_max(W).
  double theorem3_k = 0.0, theorem3_rhs = 0.0;
  Eigen::MatrixXd M;              ///< (I - dt (A - L C))^-1 dt for dt_M
  double dt_M = -1.0;
};

struct Estimate {
  double t = 0.0;
  long sample = 0;
  Eigen::Matrix3Xd forces;        ///< (3, NF) estimated forces, world frame, N
  Eigen::VectorXd tau0;           ///< (n) estimated proximal torsions, 1/m
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd sensors;       ///< (3, NS) estimated sensor positions, m
  double residual = 0.0;          ///< RMS distance measured vs estimated sensors, m
  double distal_torsion = 0.0;    ///< max |tau_L|, 1/m
  double force_diffusion = 0.0;   ///< ||Omega_F|| (eq. 12) at this sample
  int mode = 0;
};

/// Streaming force and shape estimator: owns a PCS model and the switched observer. Feed one
/// sample at a time; not thread-safe (one per thread).
class Estimator {
 public:
  Estimator(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
            ObserverOptions observer = {}, PcsOptions pcs = {})
      : model_(std::move(robot), std::move(force_fractions), std::move(sensor_fractions), pcs), opt_(observer) {
    opt_.validate();
    if (model_.force_count() < 1) throw InputError("Estimator: need at least one force location");
    if (model_.sensor_count() < 1) throw InputError("Estimator: need at least one sensor location");
    nf_ = model_.force_count();
    n_ = model_.robot().tube_count();
    ns_ = model_.sensor_count();
    reset();
  }

  const PcsModel& model() const { return model_; }
  const ObserverOptions& options() const { return opt_; }
  const ObserverMode& mode() const { return mode_; }
  int mode_count() const { return mode_.index + (started_ ? 1 : 0); }
  long samples() const { return sample_; }

  /// Back to the force-free start.
  void reset() {
    started_ = false;
    sample_ = 0;
    z_ = Eigen::VectorXd::Zero(3 * nf_ + n_);
    mode_ = ObserverMode{};
    P_.resize(3, 0);
    anchor_P_.resize(3, 0);
    have_output_ = false;
    last_q_ = Actuation{};
  }

  /// Process one sample: time t (s, non-decreasing), actuation q, measured sensor positions
  /// (3, NS) in the base frame. Returns the estimate after the update.
  Estimate update(double t, const Actuation& q, const Eigen::Matrix3Xd& measured) {
    q.validate(model_.robot(), "sample " + std::to_string(sample_ + 1));
    if (measured.cols() != ns_)
      throw InputError("sample " + std::to_string(sample_ + 1) + ": expected " + std::to_string(ns_) +
                       " sensor positions, got " + std::to_string(measured.cols()));
    if (!measured.allFinite() || !std::isfinite(t))
      throw InputError("sample " + std::to_string(sample_ + 1) + ": non-finite time or position");
    if (started_ && t < t_)
      throw InputError("sample " + std::to_string(sample_ + 1) + ": time " + Robot::num(t) + " goes backwards (previous " +
                       Robot::num(t_) + ")");
    ++sample_;
    if (!started_) start(q);
    const double dt = started_once_ ? t - t_ : opt_.default_dt;
    started_once_ = true;
    t_ = t;

    const bool switch_now = sample_ - mode_.first_sample >= opt_.dwell_samples ||
                            (opt_.switching == Switching::State &&
                             ((z_ - mode_.z_lin).head(3 * nf_).lpNorm<Eigen::Infinity>() * opt_.force_scale >
                                  opt_.state_switch_force ||
                              (q.q() - mode_.q_lin).norm() > 0.2));
    if (switch_now) linearise(q, mode_.index + 1);

    // Model output h(x, q) at the current estimate for the new q. Right after the previous
    // sample it is that sample's (nonlinear) output plus the first-order step in q, with the
    // mode's J_tauq and J_Pq (error O(dq^2); the paper's eq. 18 uses the linear C x). After a
    // mode switch, or on the first sample, the nonlinear model is evaluated.
    Eigen::VectorXd tau_L(n_), Y(3 * ns_);
    if (have_output_ && !switch_now) {
      const Eigen::VectorXd dq = q.q() - last_q_.q();
      tau_L = last_tau_L_ + J_tauq_ * dq;
      Y = last_Y_ + J_Pq_ * dq;
      predict_P(Jfp_q_ * dq);
    } else {
      if (P_.cols() && last_q_.alpha.size()) predict_P(Jfp_q_ * (q.q() - last_q_.q()));
      const PcsState st = evaluate(q, z_);
      tau_L = st.tau_L;
      Y = Eigen::Map<const Eigen::VectorXd>(st.sensor_points.data(), 3 * ns_);
    }
    const Eigen::VectorXd nu = innovation(measured, tau_L, Y, z_);  // scaled y - h(x)
    innovation_scale_ = nu.segment(n_, 3 * ns_).lpNorm<Eigen::Infinity>();
    Eigen::VectorXd f = Eigen::VectorXd::Zero(z_.size());  // eq. 14, scaled: dtau0 = -gamma J^T Pi tau_L
    f.tail(n_) = -opt_.gamma * opt_.pi * (J_tautau_.transpose() * tau_L);
    Eigen::VectorXd step = Eigen::VectorXd::Zero(z_.size());
    if (dt > 0.0) {
      if (std::abs(dt - mode_.dt_M) > 1e-9 * std::max(1.0, dt)) {
        const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(z_.size(), z_.size());
        mode_.M = (I - dt * (mode_.A - mode_.L * mode_.C)).partialPivLu().solve(dt * I);
        mode_.dt_M = dt;
      }
      step = mode_.M * (f + mode_.L * nu);
    }
    // Clip to the trust radius, evaluate the model there, and (adaptive) check the step against
    // the linear prediction; shorter retries when the model fails or the innovation grows.
    const double full = step.head(3 * nf_).lpNorm<Eigen::Infinity>() * opt_.force_scale;
    const double floor = opt_.max_force_step / 1024.0;
    double radius = opt_.adaptive_force_step ? radius_ : opt_.max_force_step;
    PcsState after;
    const Eigen::Matrix3Xd P_before = P_;
    for (int tries = 0;; ++tries) {
      dz_ = full > radius ? Eigen::VectorXd(step * (radius / full)) : step;
      bool ok = true;
      try {
        P_ = P_before;
        predict_P(Jfp_F_ * dz_.head(3 * nf_) * opt_.force_scale + Jfp_tau_ * dz_.tail(n_));
        after = evaluate(q, z_ + dz_);
      } catch (const ConvergenceError&) {
        if (tries == 8 || dz_.isZero(0.0)) throw;
        ok = false;
      }
      if (ok && !opt_.adaptive_force_step) break;
      if (ok) {
        const Eigen::Index rows = real_rows(mode_);
        const Eigen::VectorXd nu_after = innovation(measured, after.tau_L,
            Eigen::Map<const Eigen::VectorXd>(after.sensor_points.data(), 3 * ns_), z_ + dz_);
        const double before = nu.head(rows).squaredNorm();
        const double predicted = before - (nu - mode_.C * dz_).head(rows).squaredNorm();
        const double achieved = before - nu_after.head(rows).squaredNorm();
        const double rho = predicted > 0.0 ? achieved / predicted : 1.0;
        const bool at_radius = full > radius;
        if (rho >= 0.0 || tries == 8 || dz_.isZero(0.0)) {
          if (rho > 0.75 && at_radius) radius = std::min(2.0 * radius, opt_.max_force_step);
          else if (rho < 0.25) radius = std::max(0.5 * radius, floor);
          break;
        }
      }
      radius = std::max(0.25 * std::min(radius, full), floor);  // worse or no equilibrium: shorter
      if (radius <= floor && tries >= 4) radius = 0.0;            // last resort: hold the estimate
    }
    radius_ = std::max(radius, floor);
    z_ += dz_;
    last_tau_L_ = after.tau_L;
    last_Y_ = Eigen::Map<const Eigen::VectorXd>(after.sensor_points.data(), 3 * ns_);
    have_output_ = true;
    last_q_ = q;
    Estimate e;
    e.t = t;
    e.sample = sample_;
    e.forces = forces_of(z_);
    e.tau0 = z_.tail(n_);
    e.tip = after.tip;
    e.sensors = after.sensor_points;
    e.residual = std::sqrt((measured - after.sensor_points).colwise().squaredNorm().mean());
    e.distal_torsion = after.tau_L.lpNorm<Eigen::Infinity>();
    e.force_diffusion = opt_.omega_F * (J_tauF_.transpose() * after.tau_L).cwiseAbs().norm();
    e.mode = mode_.index;
    return e;
  }

  /// Dense estimated backbone (s, positions) at the last sample.
  PcsState shape() const {
    if (!started_) throw InputError("Estimator::shape: no sample processed yet");
    return model_.evaluate(last_q_, forces_of(z_), z_.tail(n_), &P_, true, &chord_);
  }

 private:
  Eigen::Matrix3Xd forces_of(const Eigen::VectorXd& z) const {
    return Eigen::Map<const Eigen::Matrix3Xd>(z.data(), 3, nf_) * opt_.force_scale;
  }

  /// Scaled innovation: [-tau_L / torsion_scale; (y - Y) / position_noise; prior rows
  /// -eps_R F; damping rows 0 (eps_D (F - F_hat) at F_hat)], in the row order of mode_.C.
  Eigen::VectorXd innovation(const Eigen::Matrix3Xd& measured, const Eigen::VectorXd& tau_L, const Eigen::VectorXd& Y,
                             const Eigen::VectorXd& z) const {
    Eigen::VectorXd nu = Eigen::VectorXd::Zero(mode_.C.rows());
    nu.head(n_) = -tau_L / opt_.torsion_scale;
    nu.segment(n_, 3 * ns_) = (Eigen::Map<const Eigen::VectorXd>(measured.data(), 3 * ns_) - Y) / opt_.position_noise;
    if (opt_.force_regularization > 0) nu.segment(n_ + 3 * ns_, 3 * nf_) = -opt_.force_regularization * z.head(3 * nf_);
    return nu;
  }
  /// Rows of m.C that are measurements or the prior (not the damping rows, which come last).
  Eigen::Index real_rows(const ObserverMode& m) const { return opt_.force_damping > 0 ? m.C.rows() - 3 * nf_ : m.C.rows(); }

  /// First-order prediction of the force points (a guess for the fixed point only).
  void predict_P(const Eigen::VectorXd& dP) {
    if (dP.size() == 3 * nf_ && dP.allFinite()) P_ += Eigen::Map<const Eigen::Matrix3Xd>(dP.data(), 3, nf_);
  }

  PcsState evaluate(const Actuation& q, const Eigen::VectorXd& z) {
    PcsState st = model_.evaluate(q, forces_of(z), z.tail(n_), P_.cols() ? &P_ : nullptr, false, &chord_);
    if ((!st.converged || !st.tau_L.allFinite()) && anchor_P_.cols() == nf_ && nf_ > 0) st = homotopy(q, z);
    if (!st.converged || !st.tau_L.allFinite()) {
      std::ostringstream os;
      os.precision(3);
      os << "sample " << sample_ << " (t = " << t_ << "): PCS fixed point did not converge (change "
         << st.fixed_point_change << " m after " << st.fixed_point_iterations << " iterations); estimated forces "
         << detail::format_vector(Eigen::Map<const Eigen::VectorXd>(z.data(), 3 * nf_) * opt_.force_scale);
      throw ConvergenceError(os.str(), st.fixed_point_change, st.fixed_point_iterations);
    }
    P_ = st.force_points;
    anchor_q_ = q;
    anchor_z_ = z;
    anchor_P_ = P_;
    return st;
  }

  /// Large loads: the P fixed point at (q, z) can fail from any single start although the
  /// model has an equilibrium there (and at every point on the way). Walk to it from the last
  /// converged evaluation in 4, then 16, equal steps of (q, z), each warm-started.
  PcsState homotopy(const Actuation& q, const Eigen::VectorXd& z) const {
    PcsState st;
    const Eigen::VectorXd q0 = anchor_q_.q(), dq = q.q() - q0, dz = z - anchor_z_;
    for (int steps : {4, 16}) {
      Eigen::Matrix3Xd P = anchor_P_;
      for (int i = 1; i <= steps; ++i) {
        const double l = double(i) / steps;
        const Eigen::VectorXd zl = anchor_z_ + l * dz;
        st = model_.evaluate(Actuation::from_q(q0 + l * dq), forces_of(zl), zl.tail(n_), &P, false, nullptr);
        if (!st.converged || !st.tau_L.allFinite()) break;
        P = st.force_points;
      }
      if (st.converged && st.tau_L.allFinite()) return st;
    }
    return st;
  }

  /// Force-free start: F = 0 and the unloaded torsion equilibrium (PCS, tau_L = 0).
  void start(const Actuation& q) {
    Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(n_);
    model_.solve(q, Eigen::Matrix3Xd::Zero(3, nf_), tau0, false);
    z_.setZero();
    z_.tail(n_) = tau0;
    radius_ = opt_.max_force_step;
    innovation_scale_ = std::numeric_limits<double>::infinity();  // unknown: full damping
    started_ = true;
    started_once_ = false;
    linearise(q, 0);
  }

  void linearise(const Actuation& q, int index) {
    const Eigen::VectorXd tau0 = z_.tail(n_);
    const PcsJacobians J = model_.jacobians(q, forces_of(z_), tau0, true, /*central=*/false);
    J_tauF_ = J.J_tauF;
    J_tautau_ = J.J_tautau;
    J_tauq_ = J.J_tauq;
    J_Pq_ = J.J_Pq;
    chord_ = J.fixed_point_inverse;
    Jfp_F_ = J.J_forcepoints_F;
    Jfp_tau_ = J.J_forcepoints_tau;
    Jfp_q_ = J.J_forcepoints_q;
    const int nx = 3 * nf_ + n_, ny = n_ + 3 * ns_;
    // Scalings: x = Sx z, y = Sy ys.
    Eigen::VectorXd sx(nx), sy(ny);
    sx << Eigen::VectorXd::Constant(3 * nf_, opt_.force_scale), Eigen::VectorXd::Ones(n_)  /* tau0 is O(1) 1/m */;
    sy << Eigen::VectorXd::Constant(n_, opt_.torsion_scale), Eigen::VectorXd::Constant(3 * ns_, opt_.position_noise);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nx, nx), C(ny, nx);
    const Eigen::MatrixXd Q = -opt_.gamma * opt_.pi * J.J_tautau.transpose();  // eq. 16
    A.bottomLeftCorner(n_, 3 * nf_) = Q * J.J_tauF;
    A.bottomRightCorner(n_, n_) = Q * J.J_tautau;
    C << J.J_tauF, J.J_tautau, J.J_PF, J.J_Ptau;
    ObserverMode m;
    m.index = index;
    m.first_sample = sample_;
    m.z_lin = z_;
    m.q_lin = q.q();
    m.A = sx.asDiagonal().inverse() * A * sx.asDiagonal();
    m.C = sy.asDiagonal().inverse() * C * sx.asDiagonal();
    const double min_re = m.A.eigenvalues().real().minCoeff();
    m.theta = std::max(opt_.theta, -min_re * 1.05 + 1e-9);
    // Pseudo-measurement rows on the forces: the ridge prior eps_R F = 0, then the damping
    // eps_D (F - F_hat) = 0 (see ObserverOptions).
    m.force_damping = opt_.force_damping * std::min(1.0, innovation_scale_ / opt_.force_damping_innovation);
    for (double eps : {opt_.force_regularization, opt_.force_damping > 0 ? std::max(m.force_damping, 1e-12) : 0.0}) {
      if (!(eps > 0)) continue;
      Eigen::MatrixXd C_aug = Eigen::MatrixXd::Zero(m.C.rows() + 3 * nf_, nx);
      C_aug.topRows(m.C.rows()) = m.C;
      C_aug.bottomLeftCorner(3 * nf_, 3 * nf_).diagonal().setConstant(eps);
      m.C = C_aug;
    }
    const ObserverGain g = observer_gain(m.A, m.C, m.theta);
    m.L = g.L;
    // The error dynamics see the real measurements and the prior, not the damping rows.
    const Eigen::Index rows_real = real_rows(m);
    m.max_real_eig_design = (m.A - m.L * m.C).eigenvalues().real().maxCoeff();
    m.max_real_eig_closed_loop =
        (m.A - m.L.leftCols(rows_real) * m.C.topRows(rows_real)).eigenvalues().real().maxCoeff();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(g.W);
    const double lmin = es.eigenvalues().minCoeff(), lmax = es.eigenvalues().maxCoeff();
    m.theorem3_k = (m.L.transpose() * g.W).norm() / lmax;
    m.theorem3_rhs = 0.5 + m.theta * lmin / lmax;
    mode_ = m;
  }

  PcsModel model_;
  ObserverOptions opt_;
  int nf_ = 0, n_ = 0, ns_ = 0;
  bool started_ = false, started_once_ = false;
  long sample_ = 0;
  double t_ = 0.0;
  Eigen::VectorXd z_, dz_;
  double radius_ = 0.0;  // adaptive trust radius (N)
  double innovation_scale_ = std::numeric_limits<double>::infinity();  // |nu_positions|_inf, last sample
  Eigen::Matrix3Xd P_;
  Actuation anchor_q_;  // the last converged model evaluation (homotopy start)
  Eigen::VectorXd anchor_z_;
  Eigen::Matrix3Xd anchor_P_;
  Eigen::MatrixXd J_tauF_, J_tautau_, J_tauq_, J_Pq_, chord_, Jfp_F_, Jfp_tau_, Jfp_q_;
  Eigen::VectorXd last_tau_L_, last_Y_;  // nonlinear output at (z_, last_q_)
  bool have_output_ = false;
  ObserverMode mode_;
  Actuation last_q_;
};

}  // namespace ctrforce
