// ctrforce — the PCS model of an externally loaded CTR (paper sec. 3): evaluation with the
// Fig. 3 fixed point, the torsion solve of Theorem 1 (distal torsions = 0), the eq. 15
// Jacobians, and the unloaded torsionally rigid PCC baseline. Immutable: every method is
// const and per-call work lives on the stack, so one model serves any number of threads.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/pcs/jacobians.hpp"
#include "ctrforce/pcs/load_basis.hpp"
#include "ctrforce/pcs/tangent.hpp"
#include "ctrforce/solver/continuation.hpp"
#include "ctrforce/solver/newton.hpp"

namespace ctrforce {

class PcsModel {
 public:
  /// `force_fractions` / `sensor_fractions`: locations as fractions of beta_1, in (0, 1].
  /// `sensor_offsets_m` (3, NS) or empty: each tracked point relative to its backbone point, in
  /// the innermost tube's material frame (TrackerFrame::sensor_offsets_m).
  PcsModel(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
           PcsOptions options = {}, Eigen::Matrix3Xd sensor_offsets_m = {})
      : d_(std::move(robot), std::move(force_fractions), std::move(sensor_fractions), options,
           std::move(sensor_offsets_m)) {}

  const Robot& robot() const { return d_.robot; }
  const PcsOptions& options() const { return d_.options; }
  /// The load inputs F (3, force_count()): point forces, or a line load's coefficients.
  int force_count() const { return basis_.empty() ? d_.force_count() : basis_.functions(); }
  /// The point forces the model applies (force_count() without a load basis).
  int point_count() const { return d_.force_count(); }
  int sensor_count() const { return d_.sensor_count(); }
  /// The point forces' locations, fractions of beta_1 (a line load's quadrature points).
  const std::vector<double>& force_fractions() const { return d_.force_fractions; }
  /// A line load's basis (pcs/load_basis.hpp), or empty: the inputs are the point forces.
  const pcs::LoadBasis& load_basis() const { return basis_; }
  const std::vector<double>& sensor_fractions() const { return d_.sensor_fractions; }
  /// (3, NS) sensor offsets, m (empty: the tracked points are on the backbone).
  const Eigen::Matrix3Xd& sensor_offsets() const { return d_.sensor_offsets; }

  /// The paper's chi and xi (eq. 9) for given force-point positions P (3, NF): no fixed point.
  PcsState explicit_pass(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                         const Eigen::Matrix3Xd& P, bool record = false) const;

  /// PCS shape with the P fixed point solved (Fig. 3). `P_guess` (3, NF) speeds it up, and so
  /// does `chord` = (I - d xi/dP)^{-1} from a nearby PcsJacobians (simplified Newton).
  /// `tolerance` > 0 overrides options().fixed_point_tolerance (m) for this evaluation;
  /// `max_sweeps` > 0 bounds its effort (not converged beyond; see pcs::fixed_point).
  PcsState evaluate(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                    const Eigen::Matrix3Xd* P_guess = nullptr, bool record = false,
                    const Eigen::MatrixXd* chord = nullptr, double tolerance = -1.0, int max_sweeps = -1) const;

  /// Proximal torsions with vanishing distal torsions (Theorem 1's goal) by damped Newton on
  /// tau0 (in: the guess), then the shape. If that fails under a large load, load continuation
  /// from the unloaded state. Throws ConvergenceError naming the residual.
  PcsState solve(const Actuation& q, const Eigen::Matrix3Xd& F, Eigen::VectorXd& tau0, bool record = true) const;

  /// Paper eq. 15 through the fixed point (see pcs/jacobians.hpp). `with_q = false` skips
  /// J_tauq and J_Pq; `central = false` uses forward differences.
  PcsJacobians jacobians(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0, bool with_q = true,
                         bool central = true) const;

  /// Analytic total derivatives (pcs/tangent.hpp) at (q, F, tau0) whose fixed point converged
  /// to the force points P (3, NF), e.g. PcsState::force_points of that evaluation.
  /// `with_chord`: also Tangents::fixed_point_inverse (one more pass). `with_locations`: NF
  /// more columns, the derivatives w.r.t. each force's arc length s_k (m).
  pcs::Tangents tangents(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                         const Eigen::Matrix3Xd& P, bool with_chord = false, bool with_locations = false) const;

  /// The same model with its forces at other fractions of beta_1 (as many, each in (0, 1]):
  /// an estimator that locates its contacts moves them with every step.
  PcsModel with_force_fractions(std::vector<double> fractions) const;
  /// The same model loaded by a distributed load in `basis`: its inputs are the coefficients
  /// (pcs/load_basis.hpp), applied as point forces at the basis's points; every derivative is
  /// w.r.t. the coefficients. Force points (PcsState, P) stay the basis's points.
  PcsModel with_load_basis(pcs::LoadBasis basis) const;
  /// The same forces, sensors and options on another robot (same tube count).
  PcsModel with_robot(Robot robot) const;

  /// (I - d xi/dP)^{-1} at a converged evaluation (P = its force points): a chord for the
  /// fixed point near it, from one explicit tangent pass.
  Eigen::MatrixXd fixed_point_chord(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                    const Eigen::Matrix3Xd& P) const;

  /// Unloaded, torsionally rigid piecewise-constant-curvature shape (the paper's PCC baseline):
  /// one circular arc per section with the stiffness-weighted curvature at theta_i = alpha_i.
  PcsState pcc(const Actuation& q, bool record = true) const;

 private:
  /// This model with its point forces at `fractions` (each checked to be in (0, 1]).
  PcsModel placed(std::vector<double> fractions) const;
  /// Checks the inputs and returns the point forces they apply (3, point_count()).
  Eigen::Matrix3Xd check_inputs(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0) const;

  pcs::Definition d_;
  pcs::LoadBasis basis_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_MODEL)
CTRFORCE_INLINE PcsState PcsModel::explicit_pass(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                 const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P,
                                                 bool record) const {
  const Eigen::Matrix3Xd Fp = check_inputs(q, F, tau0);
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  PcsState out;
  pcs::sweep(d_, q, g, Fp, tau0, P, false, record, out);
  return out;
}

CTRFORCE_INLINE PcsState PcsModel::evaluate(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                            const Eigen::Matrix3Xd* P_guess, bool record, const Eigen::MatrixXd* chord,
                                            double tolerance, int max_sweeps) const {
  const Eigen::Matrix3Xd Fp = check_inputs(q, F, tau0);
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  return pcs::fixed_point(d_, q, g, Fp, tau0, P_guess, record, chord, tolerance, max_sweeps);
}

CTRFORCE_INLINE PcsState PcsModel::solve(const Actuation& q, const Eigen::Matrix3Xd& loads, Eigen::VectorXd& tau0,
                                         bool record) const {
  const Eigen::Matrix3Xd F = check_inputs(q, loads, tau0);
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  // Newton differentiates through the fixed point: converge it far below the FD step.
  const double tight = std::min(d_.options.fixed_point_tolerance, 1e-12);
  Eigen::Matrix3Xd P;  // force points of the last converged evaluation: the next guess
  double last_tau_L = std::numeric_limits<double>::infinity(), last_change = 0.0;
  auto evaluate_at = [&](const Eigen::Matrix3Xd& Fl, const Eigen::VectorXd& t) {
    PcsState st = pcs::fixed_point(d_, q, g, Fl, t, P.cols() ? &P : nullptr, false, nullptr, tight);
    last_change = st.fixed_point_change;
    if (st.converged && st.tau_L.allFinite()) {
      P = st.force_points;
      last_tau_L = st.tau_L.lpNorm<Eigen::Infinity>();
    }
    return st;
  };
  solver::NewtonOptions newton;
  newton.residual_tolerance = d_.options.torsion_tolerance;
  newton.max_iterations = d_.options.max_torsion_iterations;
  newton.max_line_search_steps = 8;
  newton.nonmonotone = true;
  auto torsion_at = [&](const Eigen::Matrix3Xd& Fl, Eigen::VectorXd& t) {
    auto residual = [&](const Eigen::VectorXd& x, Eigen::VectorXd& r) {
      const PcsState st = evaluate_at(Fl, x);
      r = st.tau_L;
      return st.converged && r.allFinite();
    };
    return solver::newton_solve(residual, solver::forward_difference_jacobian(residual, 1e-6, 1e-6), t, newton)
        .converged();
  };
  Eigen::VectorXd t = tau0;
  bool ok = torsion_at(F, t);
  if (!ok && !F.isZero(0.0)) {
    t = tau0;
    P.resize(3, 0);
    ok = torsion_at(Eigen::Matrix3Xd::Zero(3, F.cols()), t);
    solver::ContinuationOptions co;
    co.growth = 1.0;  // equal load steps unless one fails
    co.min_step = 1.0 / 64;
    co.max_steps = 40;
    if (ok)
      ok = solver::continuation([&](double lambda, Eigen::VectorXd& x) { return torsion_at(lambda * F, x); }, t, co)
               .converged;
  }
  if (!ok) {
    std::ostringstream os;
    os.precision(3);
    os << "PCS torsion solve did not converge: distal torsion " << last_tau_L << " 1/m, fixed point change "
       << last_change << " m; alpha = " << detail::format_vector(q.alpha)
       << ", beta = " << detail::format_vector(q.beta);
    throw ConvergenceError(os.str(), last_tau_L, d_.options.max_torsion_iterations);
  }
  tau0 = t;
  return pcs::fixed_point(d_, q, g, F, tau0, P.cols() ? &P : nullptr, record, nullptr, tight);
}

CTRFORCE_INLINE PcsJacobians PcsModel::jacobians(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                 const Eigen::VectorXd& tau0, bool with_q, bool central) const {
  const Eigen::Matrix3Xd Fp = check_inputs(q, F, tau0);
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  const PcsState base = pcs::fixed_point(d_, q, g, Fp, tau0, nullptr, false);
  PcsJacobians J = pcs::jacobians(d_, q, g, Fp, tau0, base.force_points, with_q,
                                  central ? solver::DifferenceScheme::Central : solver::DifferenceScheme::Forward);
  if (!basis_.empty())
    for (Eigen::MatrixXd* M : {&J.J_tauF, &J.J_PF, &J.J_forcepoints_F}) *M = basis_.coefficient_columns(*M);
  return J;
}

CTRFORCE_INLINE pcs::Tangents PcsModel::tangents(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                 const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P,
                                                 bool with_chord, bool with_locations) const {
  const Eigen::Matrix3Xd Fp = check_inputs(q, F, tau0);
  if (P.cols() != point_count())
    throw InputError("PCS tangents: expected " + std::to_string(point_count()) + " force points, got " +
                     std::to_string(P.cols()));
  if (with_locations && !basis_.empty()) throw InputError("PCS tangents: a line load has no force locations");
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  pcs::Tangents t = pcs::tangents(d_, q, g, Fp, tau0, P, with_locations);
  if (with_chord && point_count() > 0) t.fixed_point_inverse = pcs::fixed_point_chord(d_, q, g, Fp, tau0, P);
  if (!basis_.empty())
    for (Eigen::MatrixXd* M : {&t.tau_L, &t.sensors, &t.sensor_rotations, &t.force_points})
      *M = basis_.coefficient_columns(*M);
  return t;
}

CTRFORCE_INLINE PcsModel PcsModel::with_force_fractions(std::vector<double> fractions) const {
  if (!basis_.empty()) throw InputError("PcsModel: a line load's points are its basis's");
  if (fractions.size() != d_.force_fractions.size())
    throw InputError("PcsModel: " + std::to_string(fractions.size()) + " force locations for " +
                     std::to_string(d_.force_fractions.size()) + " forces");
  return placed(std::move(fractions));
}

CTRFORCE_INLINE PcsModel PcsModel::placed(std::vector<double> fractions) const {
  PcsModel out = *this;
  for (double f : fractions)
    if (!std::isfinite(f) || f <= 0.0 || f > 1.0)
      throw InputError("PcsModel: location fraction " + Robot::num(f) + " must be in (0, 1]");
  out.d_.force_fractions = std::move(fractions);
  return out;
}

CTRFORCE_INLINE Eigen::MatrixXd PcsModel::fixed_point_chord(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                            const Eigen::VectorXd& tau0,
                                                            const Eigen::Matrix3Xd& P) const {
  const Eigen::Matrix3Xd Fp = check_inputs(q, F, tau0);
  if (P.cols() != point_count() || point_count() == 0) return Eigen::MatrixXd();
  pcs::Grid g;
  pcs::make_grid(d_, q, d_.options.pieces_per_section, g);
  return pcs::fixed_point_chord(d_, q, g, Fp, tau0, P);
}

CTRFORCE_INLINE PcsModel PcsModel::with_load_basis(pcs::LoadBasis basis) const {
  if (basis.empty() || static_cast<int>(basis.point_fractions.size()) != basis.points())
    throw InputError("PcsModel: an empty line-load basis");
  PcsModel out = placed(basis.point_fractions);
  out.basis_ = std::move(basis);
  return out;
}

CTRFORCE_INLINE PcsModel PcsModel::with_robot(Robot robot) const {
  PcsModel out(std::move(robot), d_.force_fractions, d_.sensor_fractions, d_.options, d_.sensor_offsets);
  out.basis_ = basis_;
  return out;
}

CTRFORCE_INLINE PcsState PcsModel::pcc(const Actuation& q, bool record) const {
  q.validate(d_.robot);
  pcs::Grid g;
  pcs::make_grid(d_, q, 1, g);
  const int nf = point_count();
  PcsState out;
  pcs::sweep(d_, q, g, Eigen::Matrix3Xd::Zero(3, nf), Eigen::VectorXd::Zero(d_.robot.tube_count()),
             Eigen::Matrix3Xd::Zero(3, nf), true, record, out);
  out.converged = true;
  return out;
}

CTRFORCE_INLINE Eigen::Matrix3Xd PcsModel::check_inputs(const Actuation& q, const Eigen::Matrix3Xd& F,
                                                        const Eigen::VectorXd& tau0) const {
  q.validate(d_.robot);
  if (F.cols() != force_count())
    throw InputError("PCS: expected " + std::to_string(force_count()) + " forces, got " + std::to_string(F.cols()));
  if (tau0.size() != d_.robot.tube_count())
    throw InputError("PCS: expected " + std::to_string(d_.robot.tube_count()) + " proximal torsions, got " +
                     std::to_string(tau0.size()));
  if (!F.allFinite() || !tau0.allFinite()) throw InputError("PCS: non-finite force or torsion");
  return basis_.empty() ? F : basis_.point_forces(F);
}
#endif  // CTRFORCE_DEFINE_PCS_MODEL

/// PCS shape under point loads (torsion solved so the distal torsions vanish). PCS models point
/// forces only (paper assumption A3): distributed loads are an InputError.
CTRFORCE_INLINE PcsState pcs_shape(const Robot& robot, const Actuation& q, const Loads& loads,
                                   const PcsOptions& options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_MODEL)
CTRFORCE_INLINE PcsState pcs_shape(const Robot& robot, const Actuation& q, const Loads& loads,
                                   const PcsOptions& options) {
  q.validate(robot);
  loads.validate(q.robot_length());
  if (!loads.distributed_forces.empty())
    throw InputError(
        "model pcs: distributed forces are not supported (paper assumption A3: point forces only); "
        "use model cosserat");
  std::vector<double> fractions;
  Eigen::Matrix3Xd F(3, static_cast<Eigen::Index>(loads.point_forces.size()));
  for (std::size_t k = 0; k < loads.point_forces.size(); ++k) {
    if (!(loads.point_forces[k].s > 0.0))
      throw InputError("model pcs: point force " + std::to_string(k + 1) + " at s = 0 acts on the base (no effect)");
    fractions.push_back(loads.point_forces[k].s / q.robot_length());
    F.col(static_cast<Eigen::Index>(k)) = loads.point_forces[k].force_world;
  }
  PcsModel model(robot, fractions, {}, options);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.tube_count());
  return model.solve(q, F, tau0, true);
}
#endif

/// The unloaded, torsionally rigid PCC baseline; loads are an InputError (it has none).
CTRFORCE_INLINE PcsState pcc_shape(const Robot& robot, const Actuation& q, const Loads& loads = {},
                                   const PcsOptions& options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_MODEL)
CTRFORCE_INLINE PcsState pcc_shape(const Robot& robot, const Actuation& q, const Loads& loads,
                                   const PcsOptions& options) {
  if (!loads.empty())
    throw InputError("model pcc is the unloaded, torsionally rigid baseline: it takes no loads (use pcs or cosserat)");
  return PcsModel(robot, {}, {}, options).pcc(q);
}
#endif

}  // namespace ctrforce
