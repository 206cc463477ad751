// ctrforce — Cosserat shooting: the immutable model (robot, options, scalings), the per-solve
// workspace (SUNDIALS integrators, sections, samples, the cached Jacobian) and one shooting
// evaluation r(x) (with its Jacobian from the linearised rod equations).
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
#include "ctrforce/cosserat/unloaded.hpp"
#include "ctrforce/solver/newton.hpp"

namespace ctrforce {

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
  // Index 1: the passes of an unloaded problem (the torsion state for Newton, fewer and
  // smaller fields: FieldPass).
  std::unique_ptr<detail::OdeIntegrator> single_[2], stacked_[2], profile_[2];
  Actuation q_;
  std::vector<detail::SectionData> sections_;
  std::vector<Section> sections_geom_;
  std::vector<double> breaks_, points_;  // prepare()'s scratch, kept to keep its storage
  std::vector<double> rec_s_, rec_y_;    // samples of the last plain integration
  Eigen::VectorXd last_x_;
  double last_residual_ = std::numeric_limits<double>::infinity();
  bool capture_valid_ = false;
  bool unloaded_ = false;           // the prepared problem carries no force (UnloadedShooting)
  bool jacobian_unloaded_ = false;  // the cached Jacobian is of the unloaded formulation
  double prepared_scale_ = 1.0;
  double first_converged_rate_ = 0.0;  // running share of solves converged at their first residual
  solver::JacobianCache jacobian;
  detail::StabilityReuse stability_reuse;
  std::atomic<bool> in_use{false};  // a workspace serves one solve at a time
};

namespace detail {
/// What a pass integrates: a nominal copy (CosseratLayout, or an unloaded problem's
/// TorsionLayout), then `fields` Jacobi fields of `field_size` values each. Newton's Jacobian
/// takes one field per unknown; unloaded, the torsion state and one torsion field per torsion
/// unknown (UnloadedShooting). The stability test takes one per configuration direction
/// (2 + n); unloaded, its fields have no moment part (VariationLayout::without_moments) and
/// its two tip rotations are not integrated: with no force they rotate the whole rod
/// rigidly, so their fields are the frame's own R(s)^T R(L) e_x, e_y.
struct FieldPass {
  int nominal = 0, fields = 0, field_size = 0;
  int size() const { return nominal + fields * field_size; }

  static FieldPass plain(const CosseratLayout& L, bool unloaded) {
    return {unloaded ? TorsionLayout{L.n}.size() : L.size(), 0, 0};
  }
  static FieldPass jacobian(const CosseratLayout& L, bool unloaded) {
    const TorsionLayout T{L.n};
    return unloaded ? FieldPass{T.size(), L.n, T.size()} : FieldPass{L.size(), L.n + 2, VariationLayout{L.n}.size()};
  }
  static FieldPass stability(const CosseratLayout& L, bool unloaded) {
    return unloaded ? FieldPass{L.size(), L.n, VariationLayout::without_moments(L.n).size()}
                    : FieldPass{L.size(), L.n + 2, VariationLayout{L.n}.size()};
  }
};
// The steps of a pass with fields follow the nominal state alone, as they did when the fields
// were difference copies sharing its errors: the fields weigh nothing in the error norm, and
// the nominal's weights are raised so that the norm over the whole state is the nominal's own.
inline double field_raise(const FieldPass& f) { return std::sqrt(static_cast<double>(f.size()) / f.nominal); }
inline CosseratOptions nominal_steps(CosseratOptions o, const FieldPass& f) {
  o.relative_tolerance /= field_raise(f);
  return o;
}
/// The absolute tolerances of a pass: the model's for the nominal (the torsion state's part of
/// them when that is the nominal), raised, times `factor`.
inline Eigen::VectorXd nominal_tolerances(const CosseratModel& m, const FieldPass& f, double factor) {
  Eigen::VectorXd atol = Eigen::VectorXd::Constant(f.size(), 1e300);
  atol.head(f.nominal) = m.absolute_tolerances().tail(f.nominal) * (factor / field_raise(f));
  return atol;
}
}  // namespace detail

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE CosseratWorkspace::CosseratWorkspace(const CosseratModel& model) {
  const auto& L = model.layout();
  data_.layout = L;
  data_.EI = model.EI();
  data_.EI_over_GJ = model.EI_over_GJ();
  for (int unloaded = 0; unloaded < 2; ++unloaded) {
    const auto p = detail::FieldPass::plain(L, unloaded == 1), f = detail::FieldPass::jacobian(L, unloaded == 1);
    single_[unloaded] =
        detail::make_integrator(p.size(), &data_, model.options(), detail::nominal_tolerances(model, p, 1.0));
    stacked_[unloaded] = detail::make_integrator(f.size(), &data_, detail::nominal_steps(model.options(), f),
                                                 detail::nominal_tolerances(model, f, 1.0));
  }
  if (model.options().stability_check) {
    // The stability pass needs the sign of a determinant, not 1e-7 shapes: looser tolerances.
    CosseratOptions loose = model.options();
    // Never tighter than the shape's own tolerance.
    const double tol = std::max(loose.stability_tolerance, loose.relative_tolerance);
    const double ratio = tol / loose.relative_tolerance;
    loose.relative_tolerance = tol;
    // Always Dormand-Prince (cheaper per pass than a lower order at this tolerance, and than
    // Adams, which restarts from order 1 at every section).
    for (int unloaded = 0; unloaded < 2; ++unloaded) {
      const auto f = detail::FieldPass::stability(L, unloaded == 1);
      profile_[unloaded] =
          std::make_unique<detail::ErkIntegrator>(f.size(), &data_, detail::nominal_steps(loose, f),
                                                  detail::nominal_tolerances(model, f, std::max(1.0, ratio)));
    }
  }
}
#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

namespace detail {

/// One shooting evaluation of `model` in `ws`: prepare the sections for (q, loads x scale),
/// integrate, and form the scaled boundary residual.
class Shooting {
 public:
  Shooting(const CosseratModel& model, CosseratWorkspace& ws) : m_(model), w_(ws), L_(model.layout()) {}

  /// Sections and their constant data for this actuation and load. With no force anywhere
  /// (at this scale) and `reduce`, Newton's residual and Jacobian are UnloadedShooting's.
  void prepare(const Actuation& q, const Loads& loads_unscaled, double scale, bool reduce = true);

  void initial_state(const Eigen::VectorXd& x, double* y) const;

  /// Scaled boundary residual of one copy's state at the tip, with the end torsions captured
  /// where each tube ended.
  void boundary_residual(const double* y_tip, const Eigen::VectorXd& uz_end, Eigen::Ref<Eigen::VectorXd> r) const;

  /// Integrate from s = 0 to beta_1. With `J` non-null, integrates the nominal copy and its
  /// Jacobi fields (FieldPass::jacobian) in one system (rod_rhs_with_variations: the residual's
  /// exact derivatives along the nominal's step sequence). Without `J`,
  /// records samples (at transition points and at most output_spacing apart) so that the last
  /// plain evaluation doubles as the output. r: the residual Newton solves (UnloadedShooting's
  /// on an unloaded problem); the workspace keeps the full residual's norm. False on ODE failure.
  bool integrate(const Eigen::VectorXd& x, Eigen::VectorXd& r, Eigen::MatrixXd* J);

  /// The residual alone: a plain pass that records nothing (no output points, no step cap),
  /// about a third of a recording pass; of the torsion state alone on an unloaded problem. For
  /// Newton's trial points far from convergence.
  bool residual(const Eigen::VectorXd& x, Eigen::VectorXd& r);

  /// One pass from s = 0 to beta_1 of the nominal copy and, if `stacked`, its Jacobi fields
  /// (FieldPass, after the nominal); on an unloaded problem, unless it records, of the torsion
  /// state alone. `at_point(s, section, y, uz_end)` sees the state at s = 0, at
  /// most `spacing` apart inside sections (0: no interior points) and at every section end.
  /// Leaves the end torsions per copy in uz_end_. False on ODE failure.
  template <typename AtPoint>
  bool sweep(const Eigen::VectorXd& x, OdeIntegrator& ode, bool stacked, bool record, double spacing,
             AtPoint&& at_point) {
    const bool torsion = w_.unloaded_ && !record;
    const FieldPass f = stacked ? FieldPass::jacobian(L_, torsion) : FieldPass::plain(L_, torsion);
    const int dim = f.nominal;
    const int copies = f.fields + 1;
    w_.data_.copies = 1;
    w_.data_.variations = f.fields;
    w_.data_.torsion = torsion;
    w_.data_.unloaded = false;
    double* y = ode.state();
    double* v = y + dim;  // field j: the derivative of the state by unknown j
    if (torsion) {        // the tail of the full initial state
      y_full_.resize(L_.size());
      initial_state(x, y_full_.data());
      std::copy(y_full_.data() + L_.theta, y_full_.data() + L_.size(), y);
    } else {
      initial_state(x, y);
    }
    if (stacked) initial_fields(v);
    uz_end_.setConstant(L_.n, copies, std::numeric_limits<double>::quiet_NaN());
    at_point(0.0, 0, y, uz_end_);
    ode.begin();
    const double beta1 = w_.q_.beta(0);
    for (std::size_t k = 0; k < w_.sections_.size(); ++k) {
      const Section& g = w_.sections_geom_[k];
      w_.data_.section = &w_.sections_[k];
      const double len = g.length();
      // Too short for the integrator: one explicit Euler step is exact to O(len^2). Where no
      // tube present is curved, the torsion state's right-hand side (twist rate uz, torsion
      // rate 0, for the fields too) is constant along the section: the step is exact.
      const SectionData& sd = w_.sections_[k];
      if (len < 1e-9 || (torsion && (sd.kappa.head(sd.tube_count).array() == 0.0).all())) {
        dy_.resize(ode.size());
        state_rhs(w_.data_, g.s_begin, y, dy_.data());
        for (int i = 0; i < ode.size(); ++i) y[i] += len * dy_(i);
      } else {
        if (!ode.restart(g.s_begin, g.s_end, record)) return false;
        const int pieces = spacing > 0.0 ? std::max(1, static_cast<int>(std::ceil(len / spacing - 1e-9))) : 1;
        for (int p = 1; p <= pieces; ++p) {
          const double s_out = p == pieces ? g.s_end : g.s_begin + len * p / pieces;
          if (!ode.advance(s_out)) return false;
          if (p < pieces) at_point(s_out, static_cast<int>(k), y, uz_end_);
        }
      }
      if (!Eigen::Map<const Eigen::VectorXd>(y, ode.size()).allFinite()) return false;
      for (int i = 0; i < L_.n; ++i)
        if (std::abs(w_.q_.beta(i) - g.s_end) <= 1e-12 * std::max(1.0, beta1))
          for (int c = 0; c < copies; ++c) uz_end_(i, c) = uz_of(y, c, i);
      at_point(g.s_end, static_cast<int>(k), y, uz_end_);
    }
    for (int i = 0; i < L_.n; ++i)
      for (int c = 0; c < copies; ++c)
        if (std::isnan(uz_end_(i, c))) uz_end_(i, c) = uz_of(y, c, i);  // beta_i == beta_1 merged
    return true;
  }

  /// The Jacobian of the residual from the fields of the last stacked sweep (uz_end_'s
  /// columns 1..nu hold the fields' end torsions).
  void field_jacobian(const double* y, Eigen::MatrixXd& J) const;
  /// The fields at s = 0: the derivatives of initial_state by each scaled unknown (by each
  /// torsion unknown on an unloaded problem).
  void initial_fields(double* v) const;
  /// Torsion uz_i of the nominal (c = 0) or of field c - 1 in a stacked state y.
  double uz_of(const double* y, int c, int i) const {
    if (w_.data_.torsion) return y[c * TorsionLayout{L_.n}.size() + TorsionLayout{L_.n}.uz() + i];
    const VariationLayout V = w_.data_.field_layout();
    return c == 0 ? y[L_.uz() + i] : y[L_.size() + (c - 1) * V.size() + V.uz() + i];
  }

 private:
  /// The full residual of the last sweep, ending in state y (a torsion sweep's: m = 0 at the
  /// tip), its norm kept in the workspace; then UnloadedShooting's rows on an unloaded problem.
  void sweep_residual(const Eigen::VectorXd& x, const double* y, Eigen::VectorXd& r);

  const CosseratModel& m_;
  CosseratWorkspace& w_;
  const CosseratLayout& L_;
  Eigen::MatrixXd uz_end_;  // (n, copies) end torsions of the last sweep
  Eigen::VectorXd y_full_;  // a torsion sweep's full initial state
  Eigen::VectorXd dy_;      // an Euler step's rate
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_COSSERAT_SHOOTING)
CTRFORCE_INLINE void Shooting::prepare(const Actuation& q, const Loads& loads_unscaled, double scale, bool reduce) {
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
  w_.unloaded_ = reduce && UnloadedShooting::applies(w_.sections_);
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
  OdeIntegrator& ode = J ? *w_.stacked_[w_.unloaded_] : *w_.single_[0];
  if (!sweep(x, ode, J != nullptr, record, record ? m_.options().output_spacing : 0.0, capture)) return false;
  if (J) field_jacobian(ode.state(), *J);
  sweep_residual(x, ode.state(), r);
  w_.capture_valid_ = record && r.allFinite();
  return r.allFinite();
}

CTRFORCE_INLINE bool Shooting::residual(const Eigen::VectorXd& x, Eigen::VectorXd& r) {
  w_.capture_valid_ = false;
  OdeIntegrator& ode = *w_.single_[w_.unloaded_];
  if (!sweep(x, ode, false, false, 0.0, [](double, int, const double*, const Eigen::MatrixXd&) {})) return false;
  sweep_residual(x, ode.state(), r);
  return r.allFinite();
}

CTRFORCE_INLINE void Shooting::sweep_residual(const Eigen::VectorXd& x, const double* y, Eigen::VectorXd& r) {
  r.resize(m_.unknown_count());
  if (w_.data_.torsion) {
    r.head<2>().setZero();
    for (int i = 0; i < L_.n; ++i) r(2 + i) = m_.GJ()(i) * uz_end_(i, 0) / m_.tip_moment_scale();
  } else {
    boundary_residual(y, uz_end_.col(0), r);
  }
  w_.last_x_ = x;
  w_.last_residual_ = solver::norm_of(r, solver::Norm::Infinity);
  if (w_.unloaded_) UnloadedShooting::residual(x, m_.moment_scale() / m_.tip_moment_scale(), r);
}

CTRFORCE_INLINE void Shooting::field_jacobian(const double* y, Eigen::MatrixXd& J) const {
  if (w_.unloaded_) {
    UnloadedShooting::jacobian(uz_end_, m_.GJ(), m_.tip_moment_scale(), m_.moment_scale() / m_.tip_moment_scale(), J);
    return;
  }
  const int nu = m_.unknown_count(), dim = L_.size();
  const VariationLayout V{L_.n};
  Eigen::Map<const Eigen::Matrix3d> R(y + L_.R);
  const Eigen::Vector3d mB = R.transpose() * Eigen::Map<const Eigen::Vector3d>(y + L_.m);
  J.resize(nu, nu);
  for (int j = 0; j < nu; ++j) {  // boundary_residual's derivative along field j
    const double* vj = y + dim + j * V.size();
    const Eigen::Vector3d dmB = R.transpose() * Eigen::Map<const Eigen::Vector3d>(vj + V.m) +
                                mB.cross(Eigen::Map<const Eigen::Vector3d>(vj + V.phi));
    J(0, j) = dmB.x() / m_.tip_moment_scale();
    J(1, j) = dmB.y() / m_.tip_moment_scale();
    for (int i = 0; i < L_.n; ++i) J(2 + i, j) = m_.GJ()(i) * uz_end_(i, j + 1) / m_.tip_moment_scale();
  }
}

CTRFORCE_INLINE void Shooting::initial_fields(double* v) const {
  if (w_.unloaded_) {
    Eigen::VectorXd transmission(L_.n);
    for (int i = 0; i < L_.n; ++i) transmission(i) = m_.robot().tubes[i].length() - w_.q_.beta(i);
    UnloadedShooting::initial_fields(m_.GJ(), transmission, m_.moment_scale(), v);
    return;
  }
  // initial_state is affine in x: each field is the difference of two initial states (exact).
  const VariationLayout V{L_.n};
  const int nu = m_.unknown_count(), dim = L_.size();
  Eigen::VectorXd y0(dim), y1(dim);
  initial_state(Eigen::VectorXd::Zero(nu), y0.data());
  for (int j = 0; j < nu; ++j) {
    initial_state(Eigen::VectorXd::Unit(nu, j), y1.data());
    double* vj = v + j * V.size();
    std::fill(vj, vj + V.size(), 0.0);  // the base frame is clamped: no rotation
    for (int k = 0; k < 3; ++k) vj[V.m + k] = y1(L_.m + k) - y0(L_.m + k);
    for (int i = 0; i < L_.n; ++i) {
      vj[V.theta + i] = y1(L_.theta + i) - y0(L_.theta + i);
      vj[V.uz() + i] = y1(L_.uz() + i) - y0(L_.uz() + i);
    }
  }
}

#endif  // CTRFORCE_DEFINE_COSSERAT_SHOOTING

}  // namespace detail
}  // namespace ctrforce
