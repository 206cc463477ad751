// ctrforce — the iekf's located forces (ObserverOptions::locate_forces): the arc lengths s_k
// in the state after the forces, x = [F (3 NF); s (NF)], their prior and random walk
// (ForceLocations), and what the sensors alone say about each (LocationEvidence): its information
// with every other load state free (the part of its whitened Jacobian column that no
// combination of the other columns explains) and the direction in load space along which the
// data cannot tell that location from the others (change s_k by one, the other states by
// what keeps the prediction). One tip sensor leaves the location of a contact no information
// at all: a force nearer the base, larger, bends the tip the same way. The filter's own
// covariance then holds the location only through the force prior (small forces: near the
// tip), and its band claims a place the data never saw. LocationEvidence widens the reported
// band along that direction, to the widest prior, where the data do not narrow it below that.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/estimator/load_patch.hpp"
#include "ctrforce/estimator/reduced_linearisation.hpp"
#include "ctrforce/estimator/types.hpp"

namespace ctrforce {

struct LocationEvidence {
  /// Relative threshold of the rank decision on the other columns.
  static constexpr double kRankThreshold = 1e-10;

  /// (NF) information (1/m^2) of each arc length from the data alone: 0 where the other
  /// columns explain its column.
  Eigen::VectorXd information;
  /// (4 NF, NF) the direction of each: entry 3 NF + k is 1.
  Eigen::MatrixXd direction;
  long tangents = -1;  ///< the linearisation it was made from

  /// From the whitened load Jacobian H (m, 4 NF: forces, then arc lengths).
  static LocationEvidence of(const Eigen::MatrixXd& H, int forces);

  /// `covariance` (4 NF) widened along the directions of the arc lengths whose data alone
  /// leave them wider than `prior_std` (m): the variance of s_k raised to unknown_std(k)^2
  /// there (an unlocated force's band spans the robot).
  void widen(Eigen::MatrixXd& covariance, double prior_std, const Eigen::VectorXd& unknown_std) const;
};

/// The located forces' part of the iekf's state and what it reports.
class ForceLocations {
 public:
  ForceLocations() = default;
  ForceLocations(const ObserverOptions& options, int forces)
      : nf_(options.locate_forces || options.patch_load ? forces : 0),
        nl_(options.patch_load ? 2 : nf_),
        noise_(options.location_noise) {}
  bool active() const { return nf_ > 0; }

  /// The start: s_k at the model's fractions of the length at q, as wide as the robot.
  void start(Eigen::VectorXd& x, Eigen::MatrixXd& P, const std::vector<double>& fractions, const Actuation& q) const;
  /// The random walk over dt (s), the variance held at the widest prior (a force too small to
  /// see does not locate itself, and its location stays as unknown as at the start).
  void propagate(Eigen::MatrixXd& P, double dt, const Actuation& q) const;
  /// The reported covariance (load states) of the arc lengths s = x's: at most the widest prior
  /// (the model-error allowance of a location the data barely see grows without bound; its rows
  /// and columns are scaled down, which keeps the matrix a covariance), and where the data
  /// alone leave a location unknown (LocationEvidence of the linearisation `lin`, kept while
  /// its tangents are) widened until its band reaches both ends of the robot from s_k.
  void report(Eigen::MatrixXd& covariance, const ReducedLinearisation& lin, const Actuation& q,
              const Eigen::VectorXd& x);

 private:
  static double widest(const Actuation& q) { return ObserverOptions::kMaxLocationStd * q.robot_length(); }
  int nf_ = 0, nl_ = 0;  // forces; location states (a patch: its centroid and extent)
  double noise_ = 0.0;
  LocationEvidence evidence_;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_ESTIMATOR_IEKF)
CTRFORCE_INLINE void ForceLocations::start(Eigen::VectorXd& x, Eigen::MatrixXd& P, const std::vector<double>& fractions,
                                           const Actuation& q) const {
  const double L = q.robot_length(), w = widest(q);
  for (int k = 0; k < nl_; ++k) P(3 * nf_ + k, 3 * nf_ + k) = w * w;
  if (nl_ != nf_) {  // a patch: its centroid and extent from its points' start
    const auto [lo, hi] = std::minmax_element(fractions.begin(), fractions.end());
    x(3) = 0.5 * (*lo + *hi) * L;
    x(4) = (*hi - *lo) * L * LoadPatch::kPoints / (LoadPatch::kPoints - 1);
    return;
  }
  for (int k = 0; k < nf_; ++k) x(3 * nf_ + k) = fractions[k] * L;
}

CTRFORCE_INLINE void ForceLocations::propagate(Eigen::MatrixXd& P, double dt, const Actuation& q) const {
  const double w = widest(q);
  // Held at the widest prior by scaling the row and column (a congruence: P stays a covariance;
  // clipping the diagonal alone made a patch's correlated centroid and extent indefinite).
  for (int k = 3 * nf_; k < 3 * nf_ + nl_; ++k) {
    P(k, k) += noise_ * noise_ * dt;
    if (P(k, k) <= w * w) continue;
    const double scale = w / std::sqrt(P(k, k));
    P.row(k) *= scale;
    P.col(k) *= scale;
  }
}

CTRFORCE_INLINE void ForceLocations::report(Eigen::MatrixXd& covariance, const ReducedLinearisation& lin,
                                            const Actuation& q, const Eigen::VectorXd& x) {
  if (!active() || lin.H.cols() != 3 * nf_ + nl_) return;
  if (evidence_.tangents != lin.id) {
    evidence_ = LocationEvidence::of(lin.H, nf_);
    evidence_.tangents = lin.id;
  }
  const double w = widest(q);
  for (int k = 3 * nf_; k < 3 * nf_ + nl_; ++k)
    if (covariance(k, k) > w * w) {
      const double scale = w / std::sqrt(covariance(k, k));
      covariance.row(k) *= scale;
      covariance.col(k) *= scale;
    }
  const double L = q.robot_length(), lo = ObserverOptions::kMinLocationFraction * L;
  Eigen::VectorXd reach(nf_);
  for (int k = 0; k < nf_; ++k) {
    const double s = x(3 * nf_ + k);
    reach(k) = std::max(s - lo, L - s);  // to the farther end
  }
  evidence_.widen(covariance, w, reach.cwiseMax(w));
}

CTRFORCE_INLINE LocationEvidence LocationEvidence::of(const Eigen::MatrixXd& H, int forces) {
  const Eigen::Index f = H.cols(), nf = forces;
  LocationEvidence out;
  out.information.setZero(nf);
  out.direction.setZero(f, nf);
  for (Eigen::Index k = 0; k < nf; ++k) {
    const Eigen::Index col = 3 * nf + k;
    Eigen::MatrixXd others(H.rows(), f - 1);
    others << H.leftCols(col), H.rightCols(f - col - 1);
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(others);
    qr.setThreshold(kRankThreshold);
    const Eigen::VectorXd a = qr.solve(Eigen::VectorXd(H.col(col)));  // least squares: what the others explain
    const Eigen::VectorXd rest = H.col(col) - others * a;
    out.information(k) = rest.squaredNorm();
    Eigen::VectorXd d(f);
    d << -a.head(col), 1.0, -a.tail(f - col - 1);
    out.direction.col(k) = d;
  }
  return out;
}

CTRFORCE_INLINE void LocationEvidence::widen(Eigen::MatrixXd& covariance, double prior_std,
                                             const Eigen::VectorXd& unknown_std) const {
  const Eigen::Index nf = information.size();
  if (covariance.rows() != direction.rows()) return;
  for (Eigen::Index k = 0; k < nf; ++k) {
    if (information(k) * prior_std * prior_std > 1.0) continue;  // the data narrow it below the prior
    const Eigen::Index i = 3 * nf + k;
    const double extra = unknown_std(k) * unknown_std(k) - covariance(i, i);
    if (extra > 0.0) covariance.noalias() += extra * direction.col(k) * direction.col(k).transpose();
  }
}
#endif

}  // namespace ctrforce
