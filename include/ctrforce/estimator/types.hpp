// ctrforce — estimator options, the observer's modes and one sample's estimate (plain values).
#pragma once

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/errors.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/schema/options.hpp"

namespace ctrforce {

enum class Switching { Dwell, State };

struct ObserverOptions {
  double gamma = 10.0;     ///< Theorem 1 gain, 1/s
  double pi = 1.0;         ///< Pi = pi I (positive definite)
  double omega_F = 1.0;    ///< eq. 12 diffusion scale (reported per sample)
  double theta = 20.0;     ///< decay rate of the estimation error, 1/s
  int dwell_samples = 40;  ///< re-linearise every dwell time (paper: 40 samples)
  Switching switching = Switching::State;
  /// State switching (the paper's suggested improvement, sec. 5.5; default): besides every
  /// dwell time, re-linearise as soon as any force component moved this far (N) from the
  /// mode's linearisation point, any tube rotation by state_switch_rotation (rad) or any
  /// exterior length by state_switch_insertion (m). Large load transients get fresh
  /// Jacobians when they need them; steady tracking keeps the dwell time's cost.
  double state_switch_force = 0.02;
  double state_switch_rotation = 0.2;
  double state_switch_insertion = 0.02;
  double position_noise = 1e-3;  ///< sensor position scale (m) weighting the measurements
  double torsion_scale = 0.1;    ///< tau_L pseudo-measurement scale (1/m)
  double force_scale = 0.01;     ///< force scale (N) for the state scaling
  double default_dt = 0.01;      ///< s, step used for the first sample (no previous time)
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
  /// -theta holds exactly. 0 disables it (exact docs/design.md §3 design on C).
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

  /// The option table (name, rule, unit, meaning): see schema/options.hpp.
  static const std::vector<schema::Field<ObserverOptions>>& fields();
  void validate(const std::string& source = "observer options") const;
};

/// One linearisation point of the switched system, with its gain and Theorem 3 figures.
struct ObserverMode {
  int index = 0;
  long first_sample = 0;
  Eigen::VectorXd z_lin;  ///< scaled state at linearisation
  Eigen::VectorXd q_lin;
  Eigen::MatrixXd A, C, L;     ///< scaled coordinates; C includes the force-prior rows
  double theta = 0.0;          ///< theta used (raised above -min Re eig(A) when needed)
  double force_damping = 0.0;  ///< damping weight used by this mode (scheduled, see ObserverOptions)
  /// max Re eig(A - L C) of the design (C with every pseudo-measurement row): <= -theta.
  double max_real_eig_design = 0.0;
  /// max Re eig of the error dynamics the estimator actually has (the damping rows carry no
  /// information): equal to the design value without force_damping, else slower in the
  /// directions the sensors see weakly. Always < 0.
  double max_real_eig_closed_loop = 0.0;
  Eigen::MatrixXd M;  ///< (I - dt (A - L C))^-1 dt for dt_M
  double dt_M = -1.0;
};

struct Estimate {
  double t = 0.0;
  long sample = 0;
  Eigen::Matrix3Xd forces;  ///< (3, NF) estimated forces, world frame, N
  Eigen::VectorXd tau0;     ///< (n) estimated proximal torsions, 1/m
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd sensors;      ///< (3, NS) estimated sensor positions, m
  double residual = 0.0;         ///< RMS distance measured vs estimated sensors, m
  double distal_torsion = 0.0;   ///< max |tau_L|, 1/m
  double force_diffusion = 0.0;  ///< ||Omega_F|| (eq. 12) at this sample
  int mode = 0;
};

inline const std::vector<schema::Field<ObserverOptions>>& ObserverOptions::fields() {
  using O = ObserverOptions;
  using schema::Bound;
  static const std::vector<schema::Field<O>> table = {
      {"gamma", &O::gamma, Bound::positive().up_to(1e6), "1/s", "Theorem 1 gain driving the distal torsions to zero"},
      {"pi", &O::pi, Bound::positive().up_to(1e6), "", "Pi = pi I in Theorem 1 (positive definite weight)"},
      {"omega_F", &O::omega_F, Bound::positive().up_to(1e6), "N/sqrt(s)",
       "eq. 12 diffusion scale of the Wiener forces (reported per sample)"},
      {"theta", &O::theta, Bound::positive().up_to(1e6), "1/s",
       "decay rate of the estimation error (eig(A - L C) <= -theta)"},
      {"dwell_samples", &O::dwell_samples, Bound::at_least(1).up_to(1e9), "samples",
       "re-linearise every dwell time (paper: 40 samples)"},
      {"switching",
       schema::Choice<O>{{"dwell", "state"},
                         [](const O& o) { return static_cast<int>(o.switching); },
                         [](O& o, int v) { o.switching = static_cast<Switching>(v); }},
       {},
       "",
       "mode switching: every dwell time, or also on state change (sec. 5.5)"},
      {"state_switch_force", &O::state_switch_force, Bound::positive(), "N",
       "state switching: force change from the linearisation point"},
      {"state_switch_rotation", &O::state_switch_rotation, Bound::positive(), "rad",
       "state switching: tube rotation change"},
      {"state_switch_insertion", &O::state_switch_insertion, Bound::positive(), "m",
       "state switching: exterior length change"},
      {"position_noise", &O::position_noise, Bound::closed(1e-9, 1.0), "m",
       "sensor position scale weighting the measurements"},
      {"torsion_scale", &O::torsion_scale, Bound::closed(1e-9, 1e6), "1/m",
       "scale of the tau_L = 0 pseudo-measurement"},
      {"force_scale", &O::force_scale, Bound::closed(1e-9, 1e3), "N", "force scale of the state scaling"},
      {"default_dt", &O::default_dt, Bound::positive().up_to(1e3), "s",
       "step used for the first sample (no previous time)"},
      {"max_force_step", &O::max_force_step, Bound::positive().up_to(1e3), "N",
       "trust region: largest force change in one sample"},
      {"adaptive_force_step",
       &O::adaptive_force_step,
       {},
       "",
       "adapt the trust radius to the achieved innovation reduction"},
      {"force_regularization", &O::force_regularization, Bound::non_negative().up_to(1e6), "",
       "ridge prior weight on the forces (0: off)"},
      {"force_damping", &O::force_damping, Bound::non_negative().up_to(1e6), "",
       "Levenberg-Marquardt damping of the force update (0: off)"},
      {"force_damping_innovation", &O::force_damping_innovation, Bound::positive(), "",
       "innovation (position_noise units) at which the damping is full"},
  };
  return table;
}

inline void ObserverOptions::validate(const std::string& source) const {
  schema::validate_fields(*this, fields(), source);
}

}  // namespace ctrforce
