// ctrforce — Cosserat shooting: the immutable model (robot, options, scalings), the per-solve
// workspace (SUNDIALS integrators, sections, samples, the cached Jacobian) and one shooting
// evaluation r(x) (with its Jacobian by internal numerical differentiation).
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/config.hpp"
#include "ctrforce/cosserat/integrator.hpp"
#include "ctrforce/cosserat/rod.hpp"
#include "ctrforce/cosserat/stability_reuse.hpp"
#include "ctrforce/cosserat/types.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"
#include "ctrforce/solver/newton.hpp"
#include "ctrforce/solver/num_diff.hpp"

namespace ctrforce {

/// Relative difference step of the stacked shooting Jacobian (scaled unknowns are O(1/m)).
constexpr double kShootingDifferenceStep = 1e-7;

/// The immutable part of the exact model: robot, options, stiffnesses, scalings. Cheap to share
/// between threads; each thread solves with its own CosseratWorkspace.
class CosseratModel {
 public:
  CosseratModel(Robot robot, CosseratOptions options);

  const Robot& robot() const { return robot_; }
  const CosseratOptions& options() const { return options_; }
  const detail::CosseratLayout& layout() const { return layout_; }
  int unknown_count() const { return robot_.tube_count() + 2; }
  const Eigen::VectorXd& EI() const { return EI_; }
  const Eigen::VectorXd& GJ() const { return GJ_; }
  const Eigen::VectorXd& EI_over_GJ() const { return EI_over_GJ_; }
  const Eigen::VectorXd& absolute_tolerances() const { return abstol_; }
  double tip_moment_scale() const { return tip_moment_scale_; }

  // Scaled unknowns are moments in curvature units: bending (R^T m)_xy(0) / sum EI and
  // torsional G_i J_i u_iz(0) / sum EI. Posing torsion as a moment keeps the shooting Jacobian
  // well conditioned even when G_i J_i >> E_i I_i (torsionally rigid tubes).
  Eigen::VectorXd to_scaled(const Eigen::VectorXd& u) const;
  Eigen::VectorXd from_scaled(const Eigen::VectorXd& x) const;
  double moment_scale() const { return moment_scale_; }

 private:
  Robot robot_;
  CosseratOptions options_;
  detail::CosseratLayout layout_;
  Eigen::VectorXd EI_, GJ_, EI_over_GJ_, abstol_;
  double moment_scale_ = 1.0, tip_moment_scale_ = 1.0;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE CosseratModel::CosseratModel(Robot robot, CosseratOptions options)
    : robot_(std::move(robot)), options_(options) {
  robot_.validate();
  options_.validate();
  const int n = robot_.tube_count();
  layout_.n = n;
  EI_.resize(n);
  EI_over_GJ_.resize(n);
  GJ_.resize(n);
  for (int i = 0; i < n; ++i) {
    EI_(i) = robot_.tubes[i].bending_stiffness();
    GJ_(i) = robot_.tubes[i].torsional_stiffness();
    EI_over_GJ_(i) = EI_(i) / GJ_(i);
  }
  moment_scale_ = EI_.sum();
  tip_moment_scale_ = EI_(0);
  abstol_ = Eigen::VectorXd::Constant(layout_.size(), options_.absolute_tolerance);
  abstol_.segment<3>(layout_.m).setConstant(options_.absolute_tolerance * moment_scale_);
  for (int i = 0; i < n; ++i)  // torsion error weighted by its moment, like the residual
    abstol_(layout_.uz() + i) = options_.absolute_tolerance * tip_moment_scale_ / GJ_(i);
}

CTRFORCE_INLINE Eigen::VectorXd CosseratModel::to_scaled(const Eigen::VectorXd& u) const {
  Eigen::VectorXd x = u;
  x.head<2>() /= moment_scale_;
  for (int i = 0; i < layout_.n; ++i) x(2 + i) *= GJ_(i) / moment_scale_;
  return x;
}

CTRFORCE_INLINE Eigen::VectorXd CosseratModel::from_scaled(const Eigen::VectorXd& x) const {
  Eigen::VectorXd u = x;
  u.head<2>() *= moment_scale_;
  for (int i = 0; i < layout_.n; ++i) u(2 + i) *= moment_scale_ / GJ_(i);
  return u;
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

/// Mutable per-solve state of the shooting method for one model: integrators, the sections of
/// the current actuation and load, the samples of the last integration and the Jacobian
/// reused along warm-started paths. One per thread; neither copyable nor movable (the
/// integrators point at its right-hand-side data).
class CosseratWorkspace {
 public:
  explicit CosseratWorkspace(const CosseratModel& model);
  CosseratWorkspace(const CosseratWorkspace&) = delete;
  CosseratWorkspace& operator=(const CosseratWorkspace&) = delete;

  detail::RhsData data_;
  std::unique_ptr<detail::OdeIntegrator> single_, stacked_, profile_;
  Actuation q_;
  std::vector<detail::SectionData> sections_;
  std::vector<Section> sections_geom_;
  std::vector<double> rec_s_, rec_y_;  // samples of the last plain integration
  Eigen::VectorXd last_x_;
  double last_residual_ = std::numeric_limits<double>::infinity();
  bool capture_valid_ = false;
  double prepared_scale_ = 1.0;
  solver::JacobianCache jacobian;
  detail::StabilityReuse stability_reuse;
  std::atomic<bool> in_use{false};  // a workspace serves one solve at a time
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE CosseratWorkspace::CosseratWorkspace(const CosseratModel& model) {
  const auto& L = model.layout();
  data_.layout = L;
  data_.EI = model.EI();
  data_.EI_over_GJ = model.EI_over_GJ();
  single_ = detail::make_integrator(L.size(), &data_, model.options(), model.absolute_tolerances());
  stacked_ = detail::make_integrator(L.size() * (model.unknown_count() + 1), &data_, model.options(),
                                     model.absolute_tolerances());
  if (model.options().stability_check) {
    // The stability pass needs the sign of a determinant, not 1e-7 shapes: looser tolerances.
    CosseratOptions loose = model.options();
    const double ratio = loose.stability_tolerance / loose.relative_tolerance;
    loose.relative_tolerance = loose.stability_tolerance;
    // Always Dormand-Prince (cheaper per pass than a lower order at this tolerance, and than
    // Adams, which restarts from order 1 at every section).
    profile_ = std::make_unique<detail::ErkIntegrator>(L.size() * (model.unknown_count() + 1), &data_, loose,
                                                       model.absolute_tolerances() * std::max(1.0, ratio));
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

namespace detail {

/// The running minimum of a determinant D sampled along a sweep (D = 1 where it starts), its
/// sign changes, and a parabola through the last three samples at each local minimum, so that
/// a double zero (D touching zero, e.g. a straight rod compressed in two planes at once) or two
/// close ones between samples are not stepped over.
class MarginTracker {
 public:
  MarginTracker(CosseratStability& out, double s_start);
  /// Sample at sweep coordinate x (increasing) and arc length s.
  void add(double x, double s, double D);

  /// D has a kink here (a section boundary): no parabola through samples on both sides.
  void kink() { have_ = std::min(have_, 1); }

 private:
  void lower(double D, double s);
  CosseratStability& out_;
  double previous_ = 1.0, x1_ = 0.0, D1_ = 1.0, x2_ = 0.0, D2_ = 1.0, s1_ = 0.0;
  int have_ = 1;  // the implicit D = 1 at x = 0
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE MarginTracker::MarginTracker(CosseratStability& out, double s_start) : out_(out) {
  out_.margin = 1.0;
  out_.margin_arc_length_m = s_start;
  out_.conjugate_points = 0;
}

CTRFORCE_INLINE void MarginTracker::add(double x, double s, double D) {
  if (!std::isfinite(D)) return;
  if ((D > 0.0) != (previous_ > 0.0)) ++out_.conjugate_points;
  previous_ = D;
  lower(D, s);
  if (have_ >= 2 && D1_ < D2_ && D1_ <= D) {
    const double a = ((D - D1_) / (x - x1_) - (D1_ - D2_) / (x1_ - x2_)) / (x - x2_);
    const double b = (D1_ - D2_) / (x1_ - x2_) - a * (x1_ + x2_);
    if (a > 0.0) {
      const double xv = -b / (2.0 * a);
      if (xv > x2_ && xv < x) lower(D1_ + (2.0 * a * x1_ + b) * (xv - x1_) + a * (xv - x1_) * (xv - x1_), s1_);
    }
  }
  x2_ = x1_;
  D2_ = D1_;
  x1_ = x;
  D1_ = D;
  s1_ = s;
  have_ = std::min(have_ + 1, 2);
}

CTRFORCE_INLINE void MarginTracker::lower(double D, double s) {
  if (D < out_.margin) {
    out_.margin = D;
    out_.margin_arc_length_m = s;
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

/// One shooting evaluation of `model` in `ws`: prepare the sections for (q, loads x scale),
/// integrate, and form the scaled boundary residual.
class Shooting {
 public:
  Shooting(const CosseratModel& model, CosseratWorkspace& ws) : m_(model), w_(ws), L_(model.layout()) {}

  /// Sections and their constant data for this actuation and load.
  void prepare(const Actuation& q, const Loads& loads_unscaled, double scale);

  void initial_state(const Eigen::VectorXd& x, double* y) const;

  /// Scaled boundary residual of one copy's state at the tip, with the end torsions captured
  /// where each tube ended.
  void boundary_residual(const double* y_tip, const Eigen::VectorXd& uz_end, Eigen::Ref<Eigen::VectorXd> r) const;

  /// Integrate from s = 0 to beta_1. With `J` non-null, integrates the nominal copy and one
  /// perturbed copy per unknown in one system (internal numerical differentiation: all copies
  /// share the step sequence, so the difference quotients are smooth and accurate). Without `J`,
  /// records samples (at transition points and at most output_spacing apart) so that the last
  /// plain evaluation doubles as the output. False on ODE failure.
  bool integrate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J);

  /// The residual alone: a plain pass that records nothing (no output points, no step cap),
  /// about a third of a recording pass. For Newton's trial points far from convergence.
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r);

  /// The stability test of the equilibrium whose samples were recorded last (see
  /// CosseratStability): one stacked pass from the tip to the base at the stability tolerance,
  /// carrying the nominal state and one copy per configuration direction (tip tangent about
  /// the Bishop x and y axes, each tube's twist where the tube ends). D(s) is the determinant of
  /// the copies' configuration variations at s (tangent rotation, material twist of the tubes
  /// present), evaluated at every section end and at most `stability_spacing` apart, then
  /// continued through the transmissions behind the base. Does not touch the recorded samples.
  CosseratStability stability();

  /// Cold start under load: the base moment the loads exert on the unloaded, untwisted backbone
  /// (m(0) = sum p_k x f_k + int p x w ds, one plain integration) instead of zero. Splits its
  /// axial part over the tubes in proportion to G_i J_i. Falls back to zero on ODE failure.
  Eigen::VectorXd load_moment_guess(const Actuation& q, const Loads& loads);

  /// dx/dlambda of the load scale lambda at the unloaded solution x0 of (q, loads x 0), with
  /// its Jacobian J: -J^{-1} dr/dlambda, the derivative from one plain pass at a small scale.
  /// Leaves (q, loads) prepared at that scale; NaN where the pass or J fails.
  Eigen::VectorXd load_tangent(const Actuation& q, const Loads& loads, const Eigen::VectorXd& x0,
                               const Eigen::MatrixXd& J);

  /// Total potential energy (J) of the recorded samples under `loads` (the full, unscaled
  /// loads the samples were solved for): trapezoidal quadrature per sample interval (samples
  /// include every transition point, so the integrand is smooth inside each interval).
  double energy(const Loads& loads) const;

  /// The recorded samples of the last plain integration as a result.
  void fill_result(CosseratResult& out) const;

  /// One pass from s = 0 to beta_1 of the nominal copy and, if `stacked`, one perturbed copy
  /// per unknown (steps delta_). `at_point(s, section, y, uz_end)` sees the state at s = 0, at
  /// most `spacing` apart inside sections (0: no interior points) and at every section end.
  /// Leaves the end torsions per copy in uz_end_. False on ODE failure.
  template <typename AtPoint>
  bool sweep(const Eigen::VectorXd& x, OdeIntegrator& ode, bool stacked, bool record, double spacing,
             AtPoint&& at_point) {
    const int dim = L_.size();
    const int nu = m_.unknown_count();
    const int copies = stacked ? nu + 1 : 1;
    w_.data_.copies = copies;
    solver::NumDiffOptions nd;
    nd.relative_step = nd.absolute_step = kShootingDifferenceStep;
    delta_.resize(nu);
    double* y = ode.state();
    initial_state(x, y);
    for (int j = 0; j < copies - 1; ++j) {
      delta_(j) = nd.step(x(j));
      Eigen::VectorXd xp = x;
      xp(j) += delta_(j);
      initial_state(xp, y + (j + 1) * dim);
    }
    uz_end_.setConstant(L_.n, copies, std::numeric_limits<double>::quiet_NaN());
    at_point(0.0, 0, y, uz_end_);
    ode.begin();
    const double beta1 = w_.q_.beta(0);
    for (std::size_t k = 0; k < w_.sections_.size(); ++k) {
      const Section& g = w_.sections_geom_[k];
      w_.data_.section = &w_.sections_[k];
      const double len = g.length();
      if (len < 1e-9) {
        // Too short for the integrator: one explicit Euler step is exact to O(len^2).
        Eigen::VectorXd dy(ode.size());
        for (int c = 0; c < copies; ++c) rod_rhs(w_.data_, g.s_begin, y + c * dim, dy.data() + c * dim);
        for (int i = 0; i < ode.size(); ++i) y[i] += len * dy(i);
      } else {
        if (!ode.restart(g.s_begin, g.s_end, record)) return false;
        const int pieces = spacing > 0.0 ? std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9))) : 1;
        for (int p = 1; p <= pieces; ++p) {
          const double s_out = p == pieces ? g.s_end : g.s_begin + len * p / pieces;
          if (!ode.advance(s_out)) return false;
          if (p < pieces) at_point(s_out, static_cast<int>(k), y, uz_end_);
        }
      }
      for (int c = 0; c < copies; ++c) {
        const double* yc = y + c * dim;
        if (!Eigen::Map<const Eigen::VectorXd>(yc, dim).allFinite()) return false;
        for (int i = 0; i < L_.n; ++i)
          if (std::abs(w_.q_.beta(i) - g.s_end) <= 1e-12 * std::max(1.0, beta1)) uz_end_(i, c) = yc[L_.uz() + i];
      }
      at_point(g.s_end, static_cast<int>(k), y, uz_end_);
    }
    for (int i = 0; i < L_.n; ++i)
      for (int c = 0; c < copies; ++c)
        if (std::isnan(uz_end_(i, c))) uz_end_(i, c) = y[c * dim + L_.uz() + i];  // beta_i == beta_1 merged
    return true;
  }

  /// Forward-difference Jacobian from the perturbed copies of the last stacked sweep.
  void difference_jacobian(const double* y, const Eigen::VectorXd& r, Eigen::MatrixXd& J) const;

  /// Natural boundary conditions of the rod cut at s (scaled like the residual): bending moment
  /// in the Bishop frame, and each tube's torsional moment there (frozen where the tube ended).
  void cut_conditions(const double* y, int section, const Eigen::VectorXd& uz_end, Eigen::VectorXd& b) const;

 private:
  /// Backbone position at s from the recorded samples, linear between them (loads and section
  /// ends sit on samples).
  Eigen::Vector3d recorded_position(double s) const;

  Eigen::Vector3d internal_force_at(double s) const;

  const CosseratModel& m_;
  CosseratWorkspace& w_;
  const CosseratLayout& L_;
  Eigen::VectorXd delta_;   // difference steps of the last stacked sweep
  Eigen::MatrixXd uz_end_;  // (n, copies) end torsions of the last sweep
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE void Shooting::prepare(const Actuation& q, const Loads& loads_unscaled, double scale) {
  const Loads loads = loads_unscaled.scaled(scale);
  w_.prepared_scale_ = scale;
  w_.capture_valid_ = false;
  w_.q_ = q;
  w_.sections_geom_ = segment(m_.robot(), q, loads.breakpoints());
  w_.sections_.clear();
  for (const auto& sec : w_.sections_geom_) {
    SectionData d;
    d.tube_count = sec.tube_count;
    d.kappa = sec.precurvature;
    d.sum_EI = m_.EI().head(sec.tube_count).sum();
    d.s_mid = 0.5 * (sec.s_begin + sec.s_end);
    d.n_mid = loads.internal_force(d.s_mid);
    for (const auto& df : loads.distributed_forces)
      if (df.s_begin <= d.s_mid && d.s_mid <= df.s_end) d.w += df.force_per_length_world;
    w_.sections_.push_back(d);
  }
}

CTRFORCE_INLINE void Shooting::initial_state(const Eigen::VectorXd& x, double* y) const {
  const int n = L_.n;
  std::fill(y, y + L_.size(), 0.0);
  Eigen::Map<Eigen::Matrix3d>(y + L_.R).setIdentity();
  const Eigen::VectorXd uz = m_.from_scaled(x).tail(n);
  double mz = 0.0;
  for (int i = 0; i < n; ++i) {
    mz += m_.GJ()(i) * uz(i);
    y[L_.theta + i] = w_.q_.alpha(i) + (m_.robot().tubes[i].length() - w_.q_.beta(i)) * uz(i);  // eq. 7
    y[L_.uz() + i] = uz(i);
  }
  y[L_.m + 0] = x(0) * m_.moment_scale();
  y[L_.m + 1] = x(1) * m_.moment_scale();
  y[L_.m + 2] = mz;
}

CTRFORCE_INLINE void Shooting::boundary_residual(const double* y_tip, const Eigen::VectorXd& uz_end,
                                                 Eigen::Ref<Eigen::VectorXd> r) const {
  Eigen::Map<const Eigen::Matrix3d> R(y_tip + L_.R);
  Eigen::Map<const Eigen::Vector3d> m(y_tip + L_.m);
  const Eigen::Vector3d mB = R.transpose() * m;
  r(0) = mB.x() / m_.tip_moment_scale();
  r(1) = mB.y() / m_.tip_moment_scale();
  for (int i = 0; i < L_.n; ++i) r(2 + i) = m_.GJ()(i) * uz_end(i) / m_.tip_moment_scale();
}

CTRFORCE_INLINE bool Shooting::integrate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
  w_.capture_valid_ = false;
  const int dim = L_.size();
  const bool record = J == nullptr;
  if (record) {
    w_.rec_s_.clear();
    w_.rec_y_.clear();
  }
  auto capture = [&](double s, int, const double* y, const Eigen::MatrixXd&) {
    if (!record) return;
    w_.rec_s_.push_back(s);
    w_.rec_y_.insert(w_.rec_y_.end(), y, y + dim);
  };
  OdeIntegrator& ode = J ? *w_.stacked_ : *w_.single_;
  if (!sweep(x, ode, J != nullptr, record, record ? m_.options().output_spacing : 0.0, capture)) return false;
  r.resize(m_.unknown_count());
  boundary_residual(ode.state(), uz_end_.col(0), r);
  if (J) difference_jacobian(ode.state(), r, *J);
  w_.last_x_ = x;
  w_.capture_valid_ = record && r.allFinite();
  w_.last_residual_ = solver::norm_of(r, solver::Norm::Infinity);
  return r.allFinite();
}

CTRFORCE_INLINE bool Shooting::residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) {
  w_.capture_valid_ = false;
  OdeIntegrator& ode = *w_.single_;
  if (!sweep(x, ode, false, false, 0.0, [](double, int, const double*, const Eigen::MatrixXd&) {})) return false;
  r.resize(m_.unknown_count());
  boundary_residual(ode.state(), uz_end_.col(0), r);
  w_.last_x_ = x;
  w_.last_residual_ = solver::norm_of(r, solver::Norm::Infinity);
  return r.allFinite();
}

CTRFORCE_INLINE CosseratStability Shooting::stability() {
  CosseratStability out;
  if (!w_.profile_ || w_.rec_s_.empty()) return out;
  const int dim = L_.size(), n = L_.n, nu = m_.unknown_count();
  const double L = w_.q_.beta(0), eps = 1e-7;
  OdeIntegrator& ode = *w_.profile_;
  double* y = ode.state();
  const double* tip = w_.rec_y_.data() + (w_.rec_s_.size() - 1) * dim;
  for (int c = 0; c <= nu; ++c) std::copy(tip, tip + dim, y + c * dim);
  for (int j = 0; j < 2; ++j) {  // tip tangent rotated about Bishop x, y
    Eigen::Map<Eigen::Matrix3d> R(y + (j + 1) * dim + L_.R);
    R = R * Eigen::AngleAxisd(eps, Eigen::Vector3d::Unit(j)).toRotationMatrix();
  }
  MarginTracker track(out, L);
  Eigen::MatrixXd U(nu, nu);
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  auto configuration = [&](int present) {  // U(s): columns = copies present, in angle units
    const int size = 2 + present;
    U.setZero(size, size);
    Eigen::Map<const Eigen::Matrix3d> R0(y + L_.R);
    for (int j = 0; j < size; ++j) {
      const double* yc = y + (j + 1) * dim;
      const Eigen::Matrix3d dR = R0.transpose() * Eigen::Map<const Eigen::Matrix3d>(yc + L_.R);
      const Eigen::Vector3d phi(0.5 * (dR(2, 1) - dR(1, 2)), 0.5 * (dR(0, 2) - dR(2, 0)), 0.5 * (dR(1, 0) - dR(0, 1)));
      U(0, j) = phi.x() / eps;
      U(1, j) = phi.y() / eps;
      // Material twist of tube i: Bishop-relative twist plus the Bishop frame's own rotation.
      for (int i = 0; i < present; ++i) U(2 + i, j) = (yc[L_.theta + i] - y[L_.theta + i] + phi.z()) / eps;
    }
    lu.compute(U);
    return lu.determinant();
  };
  w_.data_.copies = nu + 1;
  w_.data_.reverse = true;
  w_.data_.s_flip = L;
  struct Restore {  // the forward passes must not see the reversal
    RhsData& d;
    ~Restore() { d.reverse = false; }
  } restore{w_.data_};
  ode.begin();
  const double spacing = m_.options().stability_spacing;
  int present = 0;
  for (int k = static_cast<int>(w_.sections_.size()) - 1; k >= 0; --k) {
    const Section& g = w_.sections_geom_[k];
    w_.data_.section = &w_.sections_[k];
    for (; present < g.tube_count; ++present) y[(present + 3) * dim + L_.theta + present] += eps;  // tube ends here
    const double t0 = L - g.s_end, t1 = L - g.s_begin, len = g.length();
    if (len < 1e-9) {
      Eigen::VectorXd dy(ode.size());
      for (int c = 0; c <= nu; ++c) rod_rhs(w_.data_, g.s_end, y + c * dim, dy.data() + c * dim);
      for (int i = 0; i < ode.size(); ++i) y[i] -= len * dy(i);
      continue;
    }
    if (!ode.restart(t0, t1, false)) return out;
    track.kink();
    const int pieces = std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9)));
    for (int p = 1; p <= pieces; ++p) {
      const double t = p == pieces ? t1 : t0 + len * p / pieces;
      if (!ode.advance(t)) return out;
      if (!Eigen::Map<const Eigen::VectorXd>(y, ode.size()).allFinite()) return out;
      track.add(t, L - t, configuration(present));
    }
  }
  // The transmissions behind the base only twist, at their constant u_iz(0): continue each
  // tube's twist variation over its transmission length (all in proportion, tau in [0, 1]).
  const double D0 = configuration(n);
  Eigen::MatrixXd U0 = U, T = Eigen::MatrixXd::Zero(nu, nu);
  bool transmission = false;
  for (int i = 0; i < n; ++i) {
    const double lt = m_.robot().tubes[i].length() - w_.q_.beta(i);
    if (lt <= 0.0) continue;
    transmission = true;
    for (int j = 0; j < nu; ++j) T(2 + i, j) = lt * (y[(j + 1) * dim + L_.uz() + i] - y[L_.uz() + i]) / eps;
  }
  track.kink();
  if (transmission)
    for (int k = 1; k <= 16; ++k) {
      lu.compute(U0 - (k / 16.0) * T);
      track.add(L + k / 16.0, 0.0, lu.determinant());
    }
  out.base_determinant = transmission ? lu.determinant() : D0;
  out.computed = std::isfinite(out.base_determinant);
  out.stable = out.computed && out.margin > m_.options().stability_threshold;
  return out;
}

CTRFORCE_INLINE Eigen::VectorXd Shooting::load_moment_guess(const Actuation& q, const Loads& loads) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m_.unknown_count());
  prepare(q, loads, 0.0);
  Eigen::VectorXd r;
  if (!integrate(x, r, nullptr)) return x;
  const auto& rs = w_.rec_s_;
  auto position = [&](double s) { return recorded_position(s); };
  Eigen::Vector3d m0 = Eigen::Vector3d::Zero();
  for (const auto& f : loads.point_forces) m0 += position(f.s).cross(f.force_world);
  for (const auto& d : loads.distributed_forces)
    for (std::size_t k = 1; k < rs.size(); ++k) {
      const double a = std::max(rs[k - 1], d.s_begin), b = std::min(rs[k], d.s_end);
      if (b > a) m0 += (b - a) * (0.5 * (position(a) + position(b))).cross(d.force_per_length_world);
    }
  Eigen::VectorXd u = Eigen::VectorXd::Zero(m_.unknown_count());
  u.head<2>() = m0.head<2>();  // R(0) = I: base-frame and Bishop-frame components coincide
  const double GJ = m_.GJ().sum();
  for (int i = 0; i < L_.n; ++i) u(2 + i) = m0.z() / GJ;
  x = m_.to_scaled(u);
  return x.allFinite() ? x : Eigen::VectorXd::Zero(m_.unknown_count());
}

CTRFORCE_INLINE Eigen::VectorXd Shooting::load_tangent(const Actuation& q, const Loads& loads,
                                                       const Eigen::VectorXd& x0, const Eigen::MatrixXd& J) {
  const int nu = m_.unknown_count();
  Eigen::VectorXd t = Eigen::VectorXd::Constant(nu, std::numeric_limits<double>::quiet_NaN());
  if (J.rows() != nu || J.cols() != nu || !J.allFinite()) return t;
  const double scale = 1e-3;  // r is smooth in the load: a forward difference from r(x0, 0) = 0
  prepare(q, loads, scale);
  Eigen::VectorXd r(nu);
  if (!integrate(x0, r, nullptr)) return t;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(J);
  if (lu.rank() < nu) return t;
  t = -lu.solve(r / scale);
  return t;
}

CTRFORCE_INLINE double Shooting::energy(const Loads& loads) const {
  const auto& rs = w_.rec_s_;
  const int dim = L_.size();
  const auto& secs = w_.sections_geom_;
  // Elastic energy per length at sample j with section sec's tubes and precurvatures:
  // sum_i 1/2 E_i I_i |Rz(theta_i)^T u - kappa_i e_y|^2 + 1/2 G_i J_i u_iz^2, expanded so that
  // each tube's angle needs one sine and one cosine.
  std::vector<double> sn(L_.n), cs(L_.n);
  auto density = [&](std::size_t j, const Section& sec) {
    const double* y = w_.rec_y_.data() + j * dim;
    Eigen::Map<const Eigen::Matrix3d> R(y + L_.R);
    Eigen::Map<const Eigen::Vector3d> m(y + L_.m);
    const Eigen::Vector3d mB = R.transpose() * m;
    double ux = mB.x(), uy = mB.y(), sum_EI = 0.0;
    for (int i = 0; i < sec.tube_count; ++i) {
      const double k = m_.EI()(i) * sec.precurvature(i), th = y[L_.theta + i];
      sn[i] = std::sin(th);
      cs[i] = std::cos(th);
      ux -= k * sn[i];
      uy += k * cs[i];
      sum_EI += m_.EI()(i);
    }
    ux /= sum_EI;
    uy /= sum_EI;
    double e = 0.0;
    for (int i = 0; i < sec.tube_count; ++i) {
      const double kap = sec.precurvature(i), uz = y[L_.uz() + i];
      const double uy_material = -sn[i] * ux + cs[i] * uy;
      e += 0.5 * m_.EI()(i) * (ux * ux + uy * uy - 2.0 * kap * uy_material + kap * kap) + 0.5 * m_.GJ()(i) * uz * uz;
    }
    return e;
  };
  double E = 0.0;
  std::size_t k = 0, cached_section = secs.size();
  double right = 0.0;  // the density at sample j - 1 of section cached_section
  for (std::size_t j = 1; j < rs.size(); ++j) {
    const double mid = 0.5 * (rs[j - 1] + rs[j]);
    while (k + 1 < secs.size() && mid > secs[k].s_end) ++k;
    const double left = cached_section == k ? right : density(j - 1, secs[k]);
    right = density(j, secs[k]);
    cached_section = k;
    E += 0.5 * (left + right) * (rs[j] - rs[j - 1]);
    for (const auto& d : loads.distributed_forces) {
      const double a = std::max(rs[j - 1], d.s_begin), b = std::min(rs[j], d.s_end);
      if (b > a) E -= (b - a) * d.force_per_length_world.dot(0.5 * (recorded_position(a) + recorded_position(b)));
    }
  }
  for (int i = 0; i < L_.n; ++i) {  // the transmission behind the base twists uniformly
    const double uz0 = w_.rec_y_[L_.uz() + i];
    E += 0.5 * m_.GJ()(i) * (m_.robot().tubes[i].length() - w_.q_.beta(i)) * uz0 * uz0;
  }
  for (const auto& f : loads.point_forces) E -= f.force_world.dot(recorded_position(f.s));
  return E;
}

CTRFORCE_INLINE void Shooting::fill_result(CosseratResult& out) const {
  const std::vector<double>& s = w_.rec_s_;
  const int N = static_cast<int>(s.size());
  const int n = L_.n;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.s.resize(N);
  out.position.resize(3, N);
  out.rotation.resize(N);
  out.torsion.resize(n, N);
  out.twist.resize(n, N);
  out.moment_world.resize(3, N);
  out.force_world.resize(3, N);
  const double tol = 1e-12 * std::max(1.0, w_.q_.beta(0));
  for (int k = 0; k < N; ++k) {
    Eigen::Map<const Eigen::VectorXd> y(w_.rec_y_.data() + k * L_.size(), L_.size());
    out.s(k) = s[k];
    out.position.col(k) = y.segment<3>(L_.p);
    out.rotation[k] = Eigen::Map<const Eigen::Matrix3d>(y.data() + L_.R);
    out.moment_world.col(k) = y.segment<3>(L_.m);
    out.force_world.col(k) = internal_force_at(s[k]);
    for (int i = 0; i < n; ++i) {
      const bool present = s[k] <= w_.q_.beta(i) + tol;
      out.torsion(i, k) = present ? y(L_.uz() + i) : nan;
      out.twist(i, k) = present ? y(L_.theta + i) : nan;
    }
  }
}

CTRFORCE_INLINE void Shooting::difference_jacobian(const double* y, const Eigen::VectorXd& r,
                                                   Eigen::MatrixXd& J) const {
  const int nu = m_.unknown_count();
  J.resize(nu, nu);
  Eigen::VectorXd rp(nu);
  for (int j = 0; j < nu; ++j) {
    boundary_residual(y + (j + 1) * L_.size(), uz_end_.col(j + 1), rp);
    J.col(j) = (rp - r) / delta_(j);
  }
}

CTRFORCE_INLINE void Shooting::cut_conditions(const double* y, int section, const Eigen::VectorXd& uz_end,
                                              Eigen::VectorXd& b) const {
  Eigen::Map<const Eigen::Matrix3d> R(y + L_.R);
  Eigen::Map<const Eigen::Vector3d> m(y + L_.m);
  const Eigen::Vector3d mB = R.transpose() * m;
  b(0) = mB.x() / m_.tip_moment_scale();
  b(1) = mB.y() / m_.tip_moment_scale();
  const int present = w_.sections_[section].tube_count;
  for (int i = 0; i < L_.n; ++i) {
    const double uz = i < present && std::isnan(uz_end(i)) ? y[L_.uz() + i] : uz_end(i);
    b(2 + i) = m_.GJ()(i) * uz / m_.tip_moment_scale();
  }
}

CTRFORCE_INLINE Eigen::Vector3d Shooting::recorded_position(double s) const {
  const auto& rs = w_.rec_s_;
  const auto& ry = w_.rec_y_;
  const int dim = L_.size();
  const auto it = std::lower_bound(rs.begin(), rs.end(), s);
  const std::size_t k = std::min<std::size_t>(it - rs.begin(), rs.size() - 1);
  Eigen::Map<const Eigen::Vector3d> pk(ry.data() + k * dim + L_.p);
  if (k == 0 || rs[k] - s <= 0.0) return Eigen::Vector3d(pk);
  Eigen::Map<const Eigen::Vector3d> pj(ry.data() + (k - 1) * dim + L_.p);
  const double t = (s - rs[k - 1]) / (rs[k] - rs[k - 1]);
  return Eigen::Vector3d((1 - t) * pj + t * pk);
}

CTRFORCE_INLINE Eigen::Vector3d Shooting::internal_force_at(double s) const {
  // Sections hold the force in closed form; pick the section containing s (the proximal one
  // at a boundary, i.e. the value just before a distal point force).
  const auto& secs = w_.sections_;
  for (std::size_t k = 0; k < secs.size(); ++k)
    if (s <= w_.sections_geom_[k].s_end || k + 1 == secs.size()) return secs[k].n_mid + (secs[k].s_mid - s) * secs[k].w;
  return Eigen::Vector3d::Zero();
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace detail
}  // namespace ctrforce
