// ctrforce — following the stable equilibrium a loaded CTR is on along a path of actuations
// and loads (the simulator's physics): start on the stable equilibrium of lowest energy, follow
// it with warm starts (in substeps when the tip jumps), and where it ends (its stability
// margin through zero, or a fold) snap to the nearest stable equilibrium.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/cosserat.hpp"

namespace ctrforce {

namespace detail {

/// Loads at t in [0, 1] between two samples' loads: linear when both have the same forces
/// (positions and values interpolated), else the second.
inline Loads blend(const Loads& a, const Loads& b, double t) {
  if (a.point_forces.size() != b.point_forces.size() || a.distributed_forces.size() != b.distributed_forces.size())
    return b;
  Loads out = b;
  for (std::size_t k = 0; k < a.point_forces.size(); ++k) {
    out.point_forces[k].s = a.point_forces[k].s + t * (b.point_forces[k].s - a.point_forces[k].s);
    out.point_forces[k].force_world =
        a.point_forces[k].force_world + t * (b.point_forces[k].force_world - a.point_forces[k].force_world);
  }
  for (std::size_t k = 0; k < a.distributed_forces.size(); ++k) {
    const auto &da = a.distributed_forces[k], &db = b.distributed_forces[k];
    auto& d = out.distributed_forces[k];
    d.s_begin = da.s_begin + t * (db.s_begin - da.s_begin);
    d.s_end = da.s_end + t * (db.s_end - da.s_end);
    d.force_per_length_world = da.force_per_length_world + t * (db.force_per_length_world - da.force_per_length_world);
  }
  return out;
}

/// Follows the stable branch the robot is on from one sample to the next.
class BranchFollower {
 public:
  BranchFollower(const Robot& robot, CosseratOptions options) : options_(options) {
    options_.stable_branch = false;  // the follower decides what happens when a branch ends
    solver_ = std::make_unique<CosseratSolver>(robot, options_);
  }

  /// Where the step from (q0, l0, from) to (q1, l1) ended up.
  struct Step {
    CosseratResult result;  ///< the followed branch at (q1, l1) (maybe unstable or failed)
    bool ended = false;     ///< the branch lost stability, folded, or Newton jumped off it
    CosseratResult last;    ///< the last stable state on the branch before it ended
  };

  /// The first sample: a cold solve; an unstable one is replaced by the stable equilibrium of
  /// lowest energy (ConvergenceError when none is found). Mirror images tie in energy; the
  /// path's next actuation `next` breaks the tie (the one of lower energy there).
  CosseratResult start(const Actuation& q, const Loads& loads, const Actuation* next);

  /// Warm step. A step whose tip moves over 1 mm and 10 times the reference step (the previous
  /// sample's; NaN: not known yet) is redone in `kSubsteps` substeps, recursively, so that Newton
  /// cannot hop between branches unnoticed; a hop that survives the deepest level is a fold.
  Step follow(const Actuation& q0, const Loads& l0, const CosseratResult& from, const Actuation& q1, const Loads& l1,
              double reference_jump_m, int depth = 0);

  /// The stable equilibrium the robot snaps to at (q, loads): the one nearest (tip) to `near`,
  /// searched around `seed`.
  CosseratResult landing(const Actuation& q, const Loads& loads, const CosseratResult* seed,
                         const CosseratResult& near);

  /// The stable equilibria the search finds at (q, loads), lowest energy first; throws when
  /// there are none.
  std::vector<CosseratResult> stable_equilibria(const Actuation& q, const Loads& loads, const CosseratResult* seed);

  bool checked() const { return options_.stability_check; }

 private:
  static constexpr int kSubsteps = 4;
  static constexpr int kMaxDepth = 3;
  CosseratOptions options_;
  std::unique_ptr<CosseratSolver> solver_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_BRANCH)
CTRFORCE_INLINE CosseratResult BranchFollower::start(const Actuation& q, const Loads& loads, const Actuation* next) {
  CosseratResult r = solver_->try_solve(q, loads);
  if (r.converged() && (!checked() || r.stability.stable)) return r;
  const std::vector<CosseratResult> all = stable_equilibria(q, loads, r.converged() ? &r : nullptr);
  const CosseratResult* best = &all.front();  // lowest energy first
  if (next) {
    double best_next = std::numeric_limits<double>::infinity();
    for (const auto& e : all) {
      if (e.energy > all.front().energy + 1e-9 * std::abs(all.front().energy) + 1e-12) break;
      const CosseratResult there = solver_->try_solve(*next, loads, e.unknowns);
      if (there.converged() && there.stability.stable && there.energy < best_next) {
        best_next = there.energy;
        best = &e;
      }
    }
  }
  return *best;
}

CTRFORCE_INLINE auto BranchFollower::follow(const Actuation& q0, const Loads& l0, const CosseratResult& from,
                                            const Actuation& q1, const Loads& l1, double reference_jump_m, int depth)
    -> Step {
  Step st;
  st.last = from;
  st.result = solver_->try_solve(q1, l1, from.unknowns);
  const bool ok = st.result.converged() && (!checked() || st.result.stability.stable);
  const double jump = ok ? (st.result.tip_position() - from.tip_position()).norm() : 0.0;
  const bool suspicious = ok && jump > 1e-3 && (std::isnan(reference_jump_m) || jump > 10.0 * reference_jump_m);
  if (ok && !suspicious) return st;
  if (depth == kMaxDepth) {
    st.ended = true;  // a fold passed inside the substep: Newton landed on another branch
    return st;
  }
  CosseratResult at = from;
  double ref = std::isnan(reference_jump_m) ? std::numeric_limits<double>::quiet_NaN() : reference_jump_m / kSubsteps;
  for (int j = 1; j <= kSubsteps; ++j) {
    const double t = double(j) / kSubsteps, t0 = double(j - 1) / kSubsteps;
    Actuation qa = q0, qb = q0;
    qa.alpha = q0.alpha + t0 * (q1.alpha - q0.alpha);
    qa.beta = q0.beta + t0 * (q1.beta - q0.beta);
    qb.alpha = q0.alpha + t * (q1.alpha - q0.alpha);
    qb.beta = q0.beta + t * (q1.beta - q0.beta);
    Step sub = follow(qa, blend(l0, l1, t0), at, qb, blend(l0, l1, t), ref, depth + 1);
    if (sub.ended) {
      // The branch ended inside this substep: report the follower's state at (q1, l1) if it
      // still exists there (an unstable continuation), else what the substep found.
      if (j < kSubsteps) sub.result = solver_->try_solve(q1, l1, sub.last.unknowns);
      sub.ended = true;
      return sub;
    }
    ref = (sub.result.tip_position() - at.tip_position()).norm();
    at = sub.result;
  }
  st.result = at;
  return st;
}

CTRFORCE_INLINE CosseratResult BranchFollower::landing(const Actuation& q, const Loads& loads,
                                                       const CosseratResult* seed, const CosseratResult& near) {
  const std::vector<CosseratResult> all = stable_equilibria(q, loads, seed);
  const CosseratResult* best = &all.front();
  for (const auto& r : all)
    if ((r.tip_position() - near.tip_position()).norm() < (best->tip_position() - near.tip_position()).norm())
      best = &r;
  return *best;
}

CTRFORCE_INLINE std::vector<CosseratResult> BranchFollower::stable_equilibria(const Actuation& q, const Loads& loads,
                                                                              const CosseratResult* seed) {
  std::vector<CosseratResult> all = solver_->equilibria(q, loads, seed && seed->converged() ? seed : nullptr);
  const std::size_t found = all.size();
  if (checked())
    all.erase(std::remove_if(all.begin(), all.end(), [](const CosseratResult& r) { return !r.stability.stable; }),
              all.end());
  if (all.empty()) {
    std::ostringstream os;
    os << "only unstable equilibria found (" << found << " distinct); alpha = " << format_vector(q.alpha)
       << ", beta = " << format_vector(q.beta) << ", " << describe(loads);
    throw ConvergenceError(os.str(), std::numeric_limits<double>::quiet_NaN(), 0);
  }
  return all;
}
#endif  // CTRFORCE_DEFINE_BRANCH

}  // namespace detail

/// One sample on the followed branch.
struct BranchSample {
  CosseratResult truth;
  bool snapped = false;            ///< the stable branch ended before this sample
  double tip_jump_m = 0.0;         ///< tip displacement from the previous sample, m
  double energy_released_j = 0.0;  ///< at a snap: ended branch's energy minus the new one's, J
};

/// Stable equilibria along a sequence of (actuation, loads), one advance() per sample.
/// Throws ConvergenceError where no stable equilibrium is found.
class StableBranchFollower {
 public:
  StableBranchFollower(const Robot& robot, CosseratOptions options = {}) : follower_(robot, options) {}

  /// The equilibrium at (q, loads) on the branch followed so far. `next`: the following sample's
  /// actuation, if known (breaks the tie between mirror-image starts).
  BranchSample advance(const Actuation& q, const Loads& loads, const Actuation* next = nullptr) {
    BranchSample out;
    if (!started_) {
      out.truth = follower_.start(q, loads, next);
      started_ = true;
    } else {
      detail::BranchFollower::Step st = follower_.follow(q_, loads_, last_, q, loads, reference_jump_);
      if (st.ended) {
        const CosseratResult* seed = st.result.converged() ? &st.result : &st.last;
        out.truth = follower_.landing(q, loads, seed, st.last);
        out.snapped = true;
        // Energy of the ended branch here if it still exists (an unstable continuation), else
        // at its last stable point.
        const bool continues = st.result.converged() && !st.result.stability.stable;
        out.energy_released_j = (continues ? st.result.energy : st.last.energy) - out.truth.energy;
      } else {
        out.truth = std::move(st.result);
      }
      out.tip_jump_m = (out.truth.tip_position() - last_.tip_position()).norm();
      if (!out.snapped) reference_jump_ = out.tip_jump_m;
    }
    q_ = q;
    loads_ = loads;
    last_ = out.truth;
    return out;
  }

 private:
  detail::BranchFollower follower_;
  bool started_ = false;
  Actuation q_;
  Loads loads_;
  CosseratResult last_;
  double reference_jump_ = std::numeric_limits<double>::quiet_NaN();
};

}  // namespace ctrforce
