// ctrforce — one shape interface over the three models: the exact Cosserat rod, the PCS model
// of the paper (point loads) and the unloaded PCC baseline, chosen by an enum, with one
// result type whose field names are the same in C++, Python and the shape CSV.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat/solver.hpp"
#include "ctrforce/pcs/model.hpp"

namespace ctrforce {

enum class ShapeModelKind {
  Cosserat,  ///< exact Cosserat rod (Rucker 2010): any loads
  Pcs,       ///< the paper's PCS model: point forces only
  Pcc,       ///< unloaded, torsionally rigid piecewise-constant curvature: no loads
};

CTRFORCE_INLINE const char* to_string(ShapeModelKind k);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE const char* to_string(ShapeModelKind k) {
  switch (k) {
    case ShapeModelKind::Cosserat: return "cosserat";
    case ShapeModelKind::Pcs: return "pcs";
    case ShapeModelKind::Pcc: return "pcc";
  }
  return "?";
}
#endif

CTRFORCE_INLINE ShapeModelKind parse_shape_model(const std::string& name);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE ShapeModelKind parse_shape_model(const std::string& name) {
  for (ShapeModelKind k : {ShapeModelKind::Cosserat, ShapeModelKind::Pcs, ShapeModelKind::Pcc})
    if (name == to_string(k)) return k;
  throw InputError("unknown shape model '" + name + "' (cosserat, pcs, pcc)");
}
#endif

/// A backbone from any model. Columns are samples along s (transition points included, at most
/// the model's output_spacing apart).
struct ShapeResult {
  ShapeModelKind model = ShapeModelKind::Cosserat;
  Eigen::VectorXd s;                              ///< (N) arc length, m
  Eigen::Matrix3Xd positions;                     ///< (3, N) base frame, m
  std::vector<Eigen::Matrix3d> rotations;         ///< N x R_base_bishop
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();  ///< m
  bool converged = false;
  /// Equilibrium residual (1/m): the scaled shooting residual (Cosserat), the largest distal
  /// torsion (PCS), 0 (PCC: nothing to solve).
  double residual = 0.0;
  std::string message;
  /// Elastic stability (Cosserat only; `computed` false for PCS and PCC, which do not test it).
  CosseratStability stability;
  double energy = std::numeric_limits<double>::quiet_NaN();  ///< total potential energy, J (Cosserat)
};

struct ShapeOptions {
  CosseratOptions cosserat;
  PcsOptions pcs;
};

/// The interface: one robot, any actuation and loads. Throws InputError on bad input and
/// ConvergenceError when the model has no equilibrium.
class ShapeModel {
 public:
  virtual ~ShapeModel() = default;
  virtual ShapeModelKind kind() const = 0;
  virtual ShapeResult solve(const Actuation& q, const Loads& loads) = 0;
};

namespace detail {

class CosseratShape final : public ShapeModel {
 public:
  CosseratShape(Robot robot, const CosseratOptions& o) : solver_(std::move(robot), o) {}
  ShapeModelKind kind() const override { return ShapeModelKind::Cosserat; }
  ShapeResult solve(const Actuation& q, const Loads& loads) override { return from_cosserat(solver_.solve(q, loads)); }

  /// Every equilibrium the branch search finds, lowest energy first.
  std::vector<ShapeResult> equilibria(const Actuation& q, const Loads& loads);

  /// solve() and equilibria() from one search.
  ShapeResult solve(const Actuation& q, const Loads& loads, std::vector<ShapeResult>& all);

  static ShapeResult from_cosserat(const CosseratResult& r);

 private:
  CosseratSolver solver_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE std::vector<ShapeResult> CosseratShape::equilibria(const Actuation& q, const Loads& loads) {
  std::vector<ShapeResult> out;
  for (const auto& r : solver_.equilibria(q, loads)) out.push_back(from_cosserat(r));
  return out;
}

CTRFORCE_INLINE ShapeResult CosseratShape::solve(const Actuation& q, const Loads& loads,
                                                 std::vector<ShapeResult>& all) {
  std::vector<CosseratResult> found;
  const ShapeResult chosen = from_cosserat(solver_.solve(q, loads, found));
  all.clear();
  for (const auto& r : found) all.push_back(from_cosserat(r));
  return chosen;
}

CTRFORCE_INLINE ShapeResult CosseratShape::from_cosserat(const CosseratResult& r) {
  ShapeResult out;
  out.model = ShapeModelKind::Cosserat;
  out.s = r.s;
  out.positions = r.position;
  out.rotations = r.rotation;
  out.tip = r.tip_position();
  out.converged = r.converged();
  out.residual = r.residual;
  out.message = r.message;
  out.stability = r.stability;
  out.energy = r.energy;
  return out;
}
#endif  // CTRFORCE_DEFINE_SHAPE

CTRFORCE_INLINE ShapeResult from_pcs(ShapeModelKind kind, const PcsState& st);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE ShapeResult from_pcs(ShapeModelKind kind, const PcsState& st) {
  ShapeResult out;
  out.model = kind;
  out.s = st.s;
  out.positions = st.position;
  out.rotations = st.rotation;
  out.tip = st.tip;
  out.converged = st.converged;
  out.residual = kind == ShapeModelKind::Pcc || !st.tau_L.size() ? 0.0 : st.tau_L.lpNorm<Eigen::Infinity>();
  out.message = st.converged ? "converged" : "not converged";
  return out;
}
#endif

class PcsShape final : public ShapeModel {
 public:
  PcsShape(Robot robot, const PcsOptions& o) : robot_(std::move(robot)), options_(o) { robot_.validate(); }
  ShapeModelKind kind() const override { return ShapeModelKind::Pcs; }
  ShapeResult solve(const Actuation& q, const Loads& loads) override {
    return from_pcs(kind(), pcs_shape(robot_, q, loads, options_));
  }

 private:
  Robot robot_;
  PcsOptions options_;
};

class PccShape final : public ShapeModel {
 public:
  PccShape(Robot robot, const PcsOptions& o) : model_(std::move(robot), {}, {}, o) {}
  ShapeModelKind kind() const override { return ShapeModelKind::Pcc; }
  ShapeResult solve(const Actuation& q, const Loads& loads) override;

 private:
  PcsModel model_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE ShapeResult PccShape::solve(const Actuation& q, const Loads& loads) {
  if (!loads.empty())
    throw InputError("model pcc is the unloaded, torsionally rigid baseline: it takes no loads (use pcs or cosserat)");
  return from_pcs(kind(), model_.pcc(q));
}
#endif  // CTRFORCE_DEFINE_SHAPE

}  // namespace detail

CTRFORCE_INLINE std::unique_ptr<ShapeModel> make_shape_model(ShapeModelKind kind, Robot robot,
                                                             const ShapeOptions& options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE std::unique_ptr<ShapeModel> make_shape_model(ShapeModelKind kind, Robot robot,
                                                             const ShapeOptions& options) {
  switch (kind) {
    case ShapeModelKind::Pcs: return std::make_unique<detail::PcsShape>(std::move(robot), options.pcs);
    case ShapeModelKind::Pcc: return std::make_unique<detail::PccShape>(std::move(robot), options.pcs);
    case ShapeModelKind::Cosserat: break;
  }
  return std::make_unique<detail::CosseratShape>(std::move(robot), options.cosserat);
}
#endif

/// Every equilibrium of the exact model at (q, loads) that the branch search finds, with its
/// stability and energy, lowest energy first (CosseratSolver::equilibria).
CTRFORCE_INLINE std::vector<ShapeResult> cosserat_equilibria(const Robot& robot, const Actuation& q,
                                                             const Loads& loads = {},
                                                             const CosseratOptions& options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE std::vector<ShapeResult> cosserat_equilibria(const Robot& robot, const Actuation& q, const Loads& loads,
                                                             const CosseratOptions& options) {
  return detail::CosseratShape(robot, options).equilibria(q, loads);
}
#endif

/// The exact model's shape at (q, loads) as compute_shape returns it, and every equilibrium
/// the branch search finds (as cosserat_equilibria), from one search.
CTRFORCE_INLINE ShapeResult cosserat_shape_and_equilibria(const Robot& robot, const Actuation& q, const Loads& loads,
                                                          const CosseratOptions& options,
                                                          std::vector<ShapeResult>& all);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE ShapeResult cosserat_shape_and_equilibria(const Robot& robot, const Actuation& q, const Loads& loads,
                                                          const CosseratOptions& options,
                                                          std::vector<ShapeResult>& all) {
  return detail::CosseratShape(robot, options).solve(q, loads, all);
}
#endif

/// One shape with a fresh model.
CTRFORCE_INLINE ShapeResult compute_shape(ShapeModelKind kind, const Robot& robot, const Actuation& q,
                                          const Loads& loads = {}, const ShapeOptions& options = {});
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SHAPE)
CTRFORCE_INLINE ShapeResult compute_shape(ShapeModelKind kind, const Robot& robot, const Actuation& q,
                                          const Loads& loads, const ShapeOptions& options) {
  return make_shape_model(kind, robot, options)->solve(q, loads);
}
#endif

}  // namespace ctrforce
