// ctrforce — the PCS model linearised for an estimator's Gauss-Newton step: the whitened
// sensor residual and its derivative w.r.t. the forces, with the torsion solve (tau_L = 0)
// eliminated through the analytic tangents (pcs/tangent.hpp), and the identifiability figure
// of that derivative (paper sec. 5.5).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/estimator/measurement.hpp"
#include "ctrforce/pcs/tangent.hpp"
#include "ctrforce/pcs/types.hpp"
#include "ctrforce/solver/spd_factor.hpp"

namespace ctrforce {

/// The reduced linear model at one iterate (whitened, m = WhitenedResidual::size() rows): the
/// residual r~ after the torsion Newton step and the derivative H of the prediction w.r.t. the
/// forces with tau_L = 0 held, so that r(F + dF) ~ r~ - H dF with the torsions following.
struct ReducedLinearisation {
  Eigen::MatrixXd H;               ///< (m, 3 NF)
  Eigen::MatrixXd HtH;             ///< H^T H (3 NF, 3 NF)
  Eigen::VectorXd r;               ///< (m)
  Eigen::VectorXd torsion_offset;  ///< J_tt^-1 tau_L (n): the torsion Newton step is -(offset + gain dF)
  Eigen::MatrixXd torsion_gain;    ///< J_tt^-1 J_tF (n, 3 NF)
  Eigen::PartialPivLU<Eigen::MatrixXd> Jtt;
  Eigen::MatrixXd JYt;            ///< (m, n) prediction w.r.t. tau0
  std::vector<int> axis_sensors;  ///< whose axis rows H has (a reuse needs the same)
  Eigen::VectorXd row_noise;      ///< what each row of H, r and JYt is whitened by
  long sample = -1;               ///< where the tangents were taken (-1: none yet)
  long whitened = -1;             ///< where the noise they are whitened by was chosen (a user's count)
  long id = 0;                    ///< which tangents (a user's count: what is derived from them is kept by it)
  bool identified = false;        ///< weakest_* below are set
  double weakest_singular_value = 0.0;
  Eigen::VectorXd weakest_direction;

  /// From the tangents `t` at the evaluation `st`, for `forces` force locations (and their
  /// arc lengths where `t` has their columns: H then has 4 NF columns, [F; s]).
  static ReducedLinearisation from(const pcs::Tangents& t, const PcsState& st, const WhitenedResidual& residual,
                                   int forces);

  /// The load columns [F (3 NF); s (NF, where present)] of a tangent block M with columns
  /// [F; tau0 (n); alpha (n); s].
  static Eigen::MatrixXd load_columns(const Eigen::MatrixXd& M, int forces, int tubes) {
    const Eigen::Index f = 3 * forces, nl = M.cols() - f - 2 * tubes;
    if (nl == 0) return M.leftCols(f);
    Eigen::MatrixXd out(M.rows(), f + nl);
    out << M.leftCols(f), M.rightCols(nl);
    return out;
  }

  /// Whether a sample starts from these tangents (which then also fix the tracker noise it
  /// weighs by: a learned noise enters with the next tangents, at most max_age samples later,
  /// so that H, H^T H and what is kept with them stay valid).
  bool reusable(long at_sample, const WhitenedResidual& learned, long max_age) const {
    return sample >= 0 && at_sample - sample < max_age && at_sample - whitened < max_age &&
           axis_sensors == learned.axis_sensors() && row_noise.size() == learned.size();
  }

  /// The same tangents at a new evaluation: only r~ and the torsion offset change.
  void refresh(const PcsState& st, const WhitenedResidual& residual) {
    torsion_offset = Jtt.solve(st.tau_L);
    r = residual.at(st) + JYt * torsion_offset;
  }

  /// Smallest singular value of H and its right singular vector, once per linearisation
  /// (above six states by inverse iteration on H^T H, warm-started from `warm`).
  void identify(const Eigen::VectorXd& warm);
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_REDUCED_LINEARISATION)
CTRFORCE_INLINE ReducedLinearisation ReducedLinearisation::from(const pcs::Tangents& t, const PcsState& st,
                                                                const WhitenedResidual& residual, int forces) {
  const int f = 3 * forces, n = static_cast<int>(t.tau_L.rows());
  const Eigen::MatrixXd Hv = residual.prediction_jacobian(t, st);  // (m, 3 NF + 2 n)
  ReducedLinearisation lin;
  lin.axis_sensors = residual.axis_sensors();
  lin.row_noise = residual.row_noise();
  lin.Jtt.compute(t.tau_L.middleCols(f, n));
  lin.JYt = Hv.middleCols(f, n);
  lin.torsion_gain = lin.Jtt.solve(load_columns(t.tau_L, forces, n));
  lin.H = load_columns(Hv, forces, n) - lin.JYt * lin.torsion_gain;
  const auto loads = lin.H.cols();
  lin.HtH.setZero(loads, loads);
  lin.HtH.selfadjointView<Eigen::Lower>().rankUpdate(lin.H.transpose());
  lin.HtH.triangularView<Eigen::StrictlyUpper>() = lin.HtH.transpose();
  lin.refresh(st, residual);
  return lin;
}

CTRFORCE_INLINE void ReducedLinearisation::identify(const Eigen::VectorXd& warm) {
  if (identified) return;
  const Eigen::MatrixXd& M = HtH;
  if (M.rows() <= 6) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M);
    weakest_singular_value = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
    weakest_direction = es.eigenvectors().col(0);
  } else {
    const double shift = 1e-12 * std::max(1e-300, M.diagonal().maxCoeff());
    Eigen::MatrixXd Ms = M;
    Ms.diagonal().array() += shift;
    const solver::SpdFactor llt(Ms);
    Eigen::VectorXd v = warm.size() == M.rows() ? warm : Eigen::VectorXd(Eigen::VectorXd::Ones(M.rows()));
    for (int k = 0; k < 4 && llt.ok(); ++k) v = llt.solve(v).normalized();
    weakest_singular_value = std::sqrt(std::max(0.0, v.dot(M * v)));
    weakest_direction = v;
  }
  identified = true;
}
#endif  // CTRFORCE_DEFINE_ESTIMATOR_REDUCED_LINEARISATION

}  // namespace ctrforce
