// ctrforce — estimator options, the observer's modes and one sample's estimate (plain values).
#pragma once

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/estimator/line_load.hpp"
#include "ctrforce/schema/options.hpp"

namespace ctrforce {

enum class Switching { Dwell, State };

/// How the iekf learns the tracker noise (estimator/noise_learner.hpp).
enum class NoiseLearning {
  Residual,     ///< post-fit residuals plus the estimate's spread (variational Bayes)
  Innovation,   ///< prior innovations minus the prior's spread (covariance matching)
  Differences,  ///< second differences less the actuation's, and the misfit (noise_differences.hpp; default)
};

enum class EstimatorMethod {
  Iekf,  ///< iterated extended Kalman estimator on the KPCS model (default)
  Kpcs,  ///< the paper's switched stochastic observer (eq. 18, Theorem 3)
};

/// The method's name in options files, on the command line and in summaries: "iekf" or "kpcs".
inline const char* method_name(EstimatorMethod m) { return m == EstimatorMethod::Kpcs ? "kpcs" : "iekf"; }

/// How one sample's estimate came about (the estimates CSV's status column).
enum class SampleStatus {
  Ok,             ///< updated from the measurement
  Predicted,      ///< no usable measurement (non-finite position): predicted through
  NoEquilibrium,  ///< no step reached a PCS equilibrium: the previous estimate is held
};

CTRFORCE_INLINE const char* status_name(SampleStatus s);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_TYPES)
CTRFORCE_INLINE const char* status_name(SampleStatus s) {
  switch (s) {
    case SampleStatus::Ok: return "ok";
    case SampleStatus::Predicted: return "predicted";
    case SampleStatus::NoEquilibrium: return "no-equilibrium";
  }
  return "ok";
}
#endif

struct ObserverOptions {
  /// Estimation method: "iekf" (iterated extended Kalman, default) or "kpcs" (the paper's
  /// switched observer). omega_F and position_noise are shared; the IEKF options below,
  /// the observer options above and below the line.
  EstimatorMethod method = EstimatorMethod::Iekf;
  /// IEKF: at most this many Gauss-Newton linearisations per sample on the MAP cost; it stops
  /// when a full step lands where the linear model predicted to within iteration_tolerance
  /// position_noise (sensor positions) and torsion_scale (distal torsions).
  int iterations = 6;
  double iteration_tolerance = 0.05;
  /// IEKF: trust region, the largest change of any force component in one Gauss-Newton
  /// iteration (N); a longer step is damped (Levenberg-Marquardt, the weakly seen directions
  /// shortened first: solver/damped_step.hpp) and the next iteration re-linearises. It keeps
  /// the first samples and strong model error from jumping to forces on another equilibrium
  /// branch. 0 disables it.
  double iteration_force_step = 0.05;
  /// IEKF: normalised innovation (per measurement) above which the force prior is widened so
  /// that a sudden change (contact onset, release) is followed at once; 0 disables it.
  double innovation_gate = 6.0;
  /// IEKF: prior standard deviation of every force component at the first sample (N).
  double initial_force_std = 0.5;
  /// IEKF: scale of the contact forces (N), a zero-mean prior on each force component. In
  /// the directions the sensors barely see (equivalent force sets, paper sec. 5.5; the axial
  /// force of a tip sensor), where model error would otherwise drive the forces far out, it
  /// is a pseudo-measurement F = 0 of this standard deviation at every sample. Where they see,
  /// its weight fades to the one that only holds a stationary prior N(0, s^2) on the random
  /// walk and does not accumulate, so a force the data determine is not pulled toward zero
  /// (ForcePrior, estimator/force_prior.hpp). 0 disables it (the pure Wiener prior).
  double force_prior_std = 0.05;
  /// IEKF: random-walk intensity of force-rate states (N/s/sqrt(s)); > 0 adds a constant-
  /// velocity model (for ramps), 0 keeps the paper's Wiener forces.
  double force_rate_noise = 0.0;
  /// IEKF: relative 1-sigma of each tube's precurvature and stiffness that the error bars
  /// allow for (estimator/model_error.hpp): the bias a model that far off leaves in the fitted
  /// forces, which no averaging removes, is added to the reported covariance (not to the
  /// filter's). 0: the bars assume the robot model exact.
  double model_uncertainty = 0.05;
  /// IEKF: contacts at unknown points (`--forces free`): each force's arc length s_k (m from
  /// the base, along the backbone) is a state too, estimated with its force (the force
  /// locations are where they start). A force the sensors cannot tell apart from zero cannot
  /// be located: its s_k keeps its prior, at most kMaxLocationStd of the length wide.
  bool locate_forces = false;
  /// IEKF, located forces: the forces are one uniform patch at an unknown place, its
  /// resultant, centroid and extent the states (estimator/load_patch.hpp). Set by
  /// Estimator::patch_load (`--forces patch`), which makes the model it needs; not a file key.
  bool patch_load = false;
  /// IEKF, located forces: random-walk intensity of each s_k (m/sqrt(s)), the rate a sliding
  /// contact can be followed at: 0.02 lets s_k move 2 mm (1-sigma) per 10 ms sample.
  double location_noise = 0.02;
  /// IEKF, located forces: the friction coefficient of a contact on the robot's body
  /// (estimator/contact_prior.hpp): along the backbone a contact pushes at most about this
  /// times its normal force, which is the prior where the sensors barely see that direction.
  double contact_friction = 0.3;
  /// Located forces: the widest prior of s_k, as a fraction of the robot's length (the
  /// standard deviation of a location uniform over the robot is 0.29 of it).
  static constexpr double kMaxLocationStd = 0.3;
  /// Located forces stay this fraction of the length from the base at least (a force there
  /// moves nothing the sensors see).
  static constexpr double kMinLocationFraction = 0.05;
  double gamma = 10.0;  ///< Theorem 1 gain, 1/s
  double pi = 1.0;      ///< Pi = pi I (positive definite)
  /// eq. 11-12: dF = Omega_F dW with Omega_F = omega_F I (N/sqrt(s)). The IEKF's process noise:
  /// larger follows changing forces faster, smaller averages tracker noise longer. 0 (default):
  /// the IEKF learns it from its update steps (estimator/noise_learner.hpp), starting at
  /// kStartOmegaF; a value > 0 is held. The KPCS observer reports it per sample (eq. 12; the
  /// start value when 0) and is not driven by it.
  double omega_F = 0.0;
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
  /// RMS tracker noise per coordinate (m): the IEKF's measurement noise; the observer's
  /// measurement scale. 0 (default): the IEKF learns it per sensor from the data
  /// (estimator/noise_learner.hpp), starting at kStartPositionNoise, and kpcs weighs by that
  /// start value; a value > 0 is held (a tracker whose noise you know).
  double position_noise = 0.0;
  /// IEKF, learned noise levels: the forgetting horizon (samples; older samples weigh e^-1
  /// after this many) and the tracker-noise estimator (NoiseLearning).
  double noise_window = 200.0;
  NoiseLearning noise_learning = NoiseLearning::Differences;
  static constexpr double kStartPositionNoise = 1e-3;  ///< m
  static constexpr double kStartOmegaF = 0.02;         ///< N/sqrt(s)
  /// position_noise, or where it is learned its start value.
  double position_noise_or_start() const { return position_noise > 0.0 ? position_noise : kStartPositionNoise; }
  /// omega_F, or where it is learned its start value.
  double omega_F_or_start() const { return omega_F > 0.0 ? omega_F : kStartOmegaF; }
  /// Coil-axis noise of sensors that report an orientation (qw_k..qz_k in the log), rad,
  /// 1-sigma per direction of the axis tilt: the IEKF's orientation measurement noise (an EM
  /// coil's is ~0.01); 0 ignores orientations. kpcs never uses them.
  double orientation_noise = 0.01;
  double torsion_scale = 0.1;  ///< tau_L pseudo-measurement scale (1/m)
  double force_scale = 0.01;   ///< force scale (N) for the state scaling
  double default_dt = 0.01;    ///< s, step used for the first sample (no previous time)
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
  SampleStatus status = SampleStatus::Ok;
  /// Methods with error bars (iekf; empty otherwise): covariance of the stacked forces
  /// [F_1; F_2; ...] (3 NF, 3 NF), N^2: the filter's, plus the allowance for a robot model
  /// model_uncertainty off (ObserverOptions::model_uncertainty).
  Eigen::MatrixXd force_covariance;
  /// Located forces (ObserverOptions::locate_forces; empty otherwise): each force's arc
  /// length from the base along the backbone and its 1-sigma, m (NF each).
  Eigen::VectorXd locations, location_std;
  /// A line load (`--forces line[:K]`; empty otherwise): its resultant, centroid and profile
  /// (`forces` then holds its basis coefficients, each the resultant of its function).
  LineLoadEstimate line;
  /// Normalised innovation squared per measurement, nu^T S^-1 nu / (3 NS): ~1 when the noise
  /// levels are right (iekf; 0 otherwise).
  double normalized_innovation = 0.0;
  /// Identifiability (paper sec. 5.5): the smallest singular value of the whitened force
  /// Jacobian (position_noise units per N) and its unit direction in force space (3 NF).
  double weakest_singular_value = 0.0;
  Eigen::VectorXd weakest_direction;
  /// iekf: the tracker noise per sensor (m per coordinate) this sample was weighed by and the
  /// force intensity (N/sqrt(s)) of its prediction, learned (position_noise = 0, omega_F = 0)
  /// or given. Empty and 0 for kpcs.
  Eigen::VectorXd position_noise;
  double omega_F = 0.0;
  int linearisations = 0;  ///< Gauss-Newton linearisations (PCS tangents) this sample (iekf)
  int evaluations = 0;     ///< PCS evaluations this sample (iekf)

  /// 1-sigma of component `axis` of force k, N: the root of force_covariance's diagonal (0
  /// without error bars).
  double force_std(Eigen::Index k, int axis) const {
    const Eigen::Index i = 3 * k + axis;
    return i < force_covariance.rows() ? std::sqrt(std::max(0.0, force_covariance(i, i))) : 0.0;
  }
  /// (3, NF) 1-sigma of each force component, N (zeros without error bars).
  Eigen::Matrix3Xd force_std() const {
    Eigen::Matrix3Xd s(3, forces.cols());
    for (Eigen::Index k = 0; k < forces.cols(); ++k)
      for (int a = 0; a < 3; ++a) s(a, k) = force_std(k, a);
    return s;
  }
  /// (3) 1-sigma of the resultant force (the sum of the forces), N (zeros without error bars).
  Eigen::Vector3d resultant_force_std() const {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    if (force_covariance.rows() != 3 * forces.cols()) return s;
    for (int a = 0; a < 3; ++a) {
      double v = 0;
      for (Eigen::Index k = 0; k < forces.cols(); ++k)
        for (Eigen::Index j = 0; j < forces.cols(); ++j) v += force_covariance(3 * k + a, 3 * j + a);
      s(a) = std::sqrt(std::max(0.0, v));
    }
    return s;
  }
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_TYPES)
CTRFORCE_INLINE const std::vector<schema::Field<ObserverOptions>>& ObserverOptions::fields() {
  using O = ObserverOptions;
  using schema::Bound;
  static const std::vector<schema::Field<O>> table = {
      {"method",
       schema::Choice<O>{{method_name(EstimatorMethod::Iekf), method_name(EstimatorMethod::Kpcs)},
                         [](const O& o) { return static_cast<int>(o.method); },
                         [](O& o, int v) { o.method = static_cast<EstimatorMethod>(v); }},
       {},
       "",
       "estimation method: iterated extended Kalman (iekf) or the paper's switched observer (kpcs)"},
      {"iterations", &O::iterations, Bound::at_least(1).up_to(100), "", "iekf: Gauss-Newton iterations per sample"},
      {"iteration_tolerance", &O::iteration_tolerance, Bound::positive().up_to(1e3), "",
       "iekf: stop when the linear model predicts a full step to this many noise levels"},
      {"iteration_force_step", &O::iteration_force_step, Bound::non_negative().up_to(1e3), "N",
       "iekf: trust region, largest force change per Gauss-Newton iteration (0: off)"},
      {"innovation_gate", &O::innovation_gate, Bound::non_negative().up_to(1e9), "",
       "iekf: normalised innovation above which the force prior widens (0: off)"},
      {"initial_force_std", &O::initial_force_std, Bound::positive().up_to(1e3), "N",
       "iekf: prior standard deviation of the forces at the first sample"},
      {"force_prior_std", &O::force_prior_std, Bound::non_negative().up_to(1e6), "N",
       "iekf: scale of the contact forces: F = 0 prior in the directions the sensors barely see (0: off)"},
      {"force_rate_noise", &O::force_rate_noise, Bound::non_negative().up_to(1e6), "N/s/sqrt(s)",
       "iekf: > 0 adds force-rate states (constant-velocity model) with this intensity"},
      {"model_uncertainty", &O::model_uncertainty, Bound::non_negative().up_to(0.5), "",
       "iekf: relative 1-sigma of tube precurvature and stiffness in the error bars (0: exact model)"},
      {"locate_forces",
       &O::locate_forces,
       {},
       "",
       "iekf: estimate each force's arc length too (contacts at unknown points)"},
      {"location_noise", &O::location_noise, Bound::positive().up_to(1e3), "m/sqrt(s)",
       "iekf, located forces: random-walk intensity of each contact's arc length"},
      {"contact_friction", &O::contact_friction, Bound::non_negative().up_to(10), "",
       "iekf, located forces: friction coefficient of a body contact, its force along the backbone in the prior (0: "
       "off)"},
      {"gamma", &O::gamma, Bound::positive().up_to(1e6), "1/s", "Theorem 1 gain driving the distal torsions to zero"},
      {"pi", &O::pi, Bound::positive().up_to(1e6), "", "Pi = pi I in Theorem 1 (positive definite weight)"},
      {"omega_F", &O::omega_F, Bound::non_negative().up_to(1e6), "N/sqrt(s)",
       "eq. 11-12 Wiener force intensity: the iekf's process noise, 0: learned (kpcs: reported only)"},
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
      {"position_noise", &O::position_noise, Bound::closed(1e-9, 1.0).or_zero(), "m",
       "RMS tracker noise per coordinate (iekf: measurement noise, 0: learned per sensor; kpcs: weight)"},
      {"noise_window", &O::noise_window, Bound::at_least(1.0).up_to(1e9), "samples",
       "iekf: forgetting horizon of the learned noise levels"},
      {"noise_learning",
       schema::Choice<O>{{"residual", "innovation", "differences"},
                         [](const O& o) { return static_cast<int>(o.noise_learning); },
                         [](O& o, int v) { o.noise_learning = static_cast<NoiseLearning>(v); }},
       {},
       "",
       "iekf: tracker noise from post-fit residuals (variational Bayes), prior innovations or the measurements' second "
       "differences"},
      {"orientation_noise", &O::orientation_noise, Bound::non_negative().up_to(1.0), "rad",
       "iekf: 1-sigma of a measured coil axis per direction (0: orientations unused)"},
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
#endif

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_TYPES)
CTRFORCE_INLINE void ObserverOptions::validate(const std::string& source) const {
  schema::validate_fields(*this, fields(), source);
  if (locate_forces && method != EstimatorMethod::Iekf)
    throw InputError(source + ": locate_forces (contacts at unknown points) needs method = \"iekf\"");
  if (locate_forces && force_rate_noise > 0.0)
    throw InputError(source + ": locate_forces does not combine with force_rate_noise (force-rate states)");
}
#endif

}  // namespace ctrforce
