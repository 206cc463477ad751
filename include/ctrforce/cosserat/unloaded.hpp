// ctrforce — the shooting problem of an unloaded robot (no force anywhere) posed on the
// equilibria's own manifold: the residual Newton solves there, its Jacobian from torsion-only
// Jacobi fields, and those fields' start (docs/explanation/models.md, "Unloaded robots").
#pragma once

#include <algorithm>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/cosserat/rod.hpp"

namespace ctrforce::detail {

/// With no force, m' = -p' x n = 0: the moment m is constant along the backbone, and since it
/// vanishes at the tip, it vanishes everywhere at every equilibrium. Newton then solves
///   r = [m(0) / E_1 I_1,  G_i J_i u_iz(beta_i) / E_1 I_1 for the tubes i = 2..n]
/// (m(0) in the base frame: the bending unknowns and sum_i G_i J_i u_iz(0), linear in the
/// unknowns). Its roots are the full residual's: with m = 0 the tubes' torsional moments sum
/// to a constant (the precurvature terms of u_iz' cancel in the sum), so the first tube's end
/// torsion is zero when the others' are and m(0) = 0. Newton steps from a point with m(0) = 0
/// keep it (the first three rows are linear), so the moment stays zero along every variation
/// it takes and the Jacobi fields carry no moment part (VariationLayout::without_moments): one
/// per torsion unknown, 3 + 2n values, against 2 + n fields of 6 + 2n in general.
struct UnloadedShooting {
  /// True if no section carries a force (the problem is unloaded at its prepared scale).
  static bool applies(const std::vector<SectionData>& sections) {
    for (const SectionData& d : sections)
      if (!d.n_mid.isZero(0.0) || !d.w.isZero(0.0)) return false;
    return true;
  }

  /// Rows 0..2 of the full residual r replaced by m(0) / E_1 I_1 at scaled unknowns x, whose
  /// moments are in sum-EI curvature units (`ratio` = sum E_i I_i / E_1 I_1).
  static void residual(const Eigen::VectorXd& x, double ratio, Eigen::Ref<Eigen::VectorXd> r) {
    r(0) = ratio * x(0);
    r(1) = ratio * x(1);
    r(2) = ratio * x.tail(x.size() - 2).sum();
  }

  /// The Jacobian of residual() from the end torsions of a sweep with one field per torsion
  /// unknown (uz_end (n, 1 + n): column 1 + j the field by x_{2+j}); rows 3.. do not depend on
  /// the bending unknowns along the manifold.
  static void jacobian(const Eigen::MatrixXd& uz_end, const Eigen::VectorXd& GJ, double tip_moment_scale, double ratio,
                       Eigen::MatrixXd& J) {
    const int n = static_cast<int>(GJ.size());
    J.setZero(n + 2, n + 2);
    J(0, 0) = ratio;
    J(1, 1) = ratio;
    J.row(2).tail(n).setConstant(ratio);
    for (int i = 1; i < n; ++i)
      for (int j = 0; j < n; ++j) J(2 + i, 2 + j) = GJ(i) * uz_end(i, 1 + j) / tip_moment_scale;
  }

  /// Field j at s = 0 (TorsionLayout): the derivative of the initial twist and torsion of
  /// tube j by x_{2+j} = G_j J_j u_jz(0) / sum EI.
  static void initial_fields(const Eigen::VectorXd& GJ, const Eigen::VectorXd& transmission_m, double moment_scale,
                             double* v) {
    const int n = static_cast<int>(GJ.size());
    const TorsionLayout V{n};
    for (int j = 0; j < n; ++j) {
      double* vj = v + j * V.size();
      std::fill(vj, vj + V.size(), 0.0);
      const double duz = moment_scale / GJ(j);
      vj[V.theta + j] = transmission_m(j) * duz;
      vj[V.uz() + j] = duz;
    }
  }
};

}  // namespace ctrforce::detail
