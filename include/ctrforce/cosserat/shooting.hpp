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

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat/integrator.hpp"
#include "ctrforce/cosserat/rod.hpp"
#include "ctrforce/cosserat/stability_reuse.hpp"
#include "ctrforce/cosserat/types.hpp"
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
  std::vector<double> breaks_, points_;  // prepare()'s scratch, kept to keep its storage
  std::vector<double> rec_s_, rec_y_;    // samples of the last plain integration
  Eigen::VectorXd last_x_;
  double last_residual_ = std::numeric_limits<double>::infinity();
  bool capture_valid_ = false;
  double prepared_scale_ = 1.0;
  double first_converged_rate_ = 0.0;  // running share of solves converged at their first residual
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
    // Never tighter than the shape's own tolerance.
    const double tol = std::max(loose.stability_tolerance, loose.relative_tolerance);
    const double ratio = tol / loose.relative_tolerance;
    loose.relative_tolerance = tol;
    // Always Dormand-Prince (cheaper per pass than a lower order at this tolerance, and than
    // Adams, which restarts from order 1 at every section).
    profile_ = std::make_unique<detail::ErkIntegrator>(L.size() * (model.unknown_count() + 1), &data_, loose,
                                                       model.absolute_tolerances() * std::max(1.0, ratio));
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

namespace detail {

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

 private:
  const CosseratModel& m_;
  CosseratWorkspace& w_;
  const CosseratLayout& L_;
  Eigen::VectorXd delta_;   // difference steps of the last stacked sweep
  Eigen::MatrixXd uz_end_;  // (n, copies) end torsions of the last sweep
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE void Shooting::prepare(const Actuation& q, const Loads& loads_unscaled, double scale) {
  // Everything in place (sections, their vectors, the break list): a warm solve allocates
  // nothing here. The scale multiplies forces only, so the unscaled loads serve.
  const Loads& loads = loads_unscaled;
  w_.prepared_scale_ = scale;
  w_.capture_valid_ = false;
  w_.q_ = q;
  loads.breakpoints_into(w_.breaks_);
  segment_into(m_.robot(), q, w_.breaks_, w_.sections_geom_, w_.points_);
  w_.sections_.resize(w_.sections_geom_.size());
  for (std::size_t j = 0; j < w_.sections_geom_.size(); ++j) {
    const auto& sec = w_.sections_geom_[j];
    SectionData& d = w_.sections_[j];
    d.tube_count = sec.tube_count;
    d.kappa = sec.precurvature;
    d.sum_EI = m_.EI().head(sec.tube_count).sum();
    d.s_mid = 0.5 * (sec.s_begin + sec.s_end);
    d.n_mid = scale * loads.internal_force(d.s_mid);
    d.w.setZero();
    for (const auto& df : loads.distributed_forces)
      if (df.s_begin <= d.s_mid && d.s_mid <= df.s_end) d.w += scale * df.force_per_length_world;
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

#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace detail
}  // namespace ctrforce
