// ctrforce — analytic total derivatives of a converged PCS evaluation (forward mode through the
// sweep, the Fig. 3 fixed point solved by the implicit function theorem) at the cost of about
// two sweeps, whatever the number of forces and sensors.
//
// Tangent state per corner, world frame: x = [dphi (rotation increment, dR = [dphi]x R), dp,
// dtheta (n), dtau (n), dmu (3)], with dmu = sum over distal force points of dP_k x F_k: the
// part of the moment's change that comes from the force points moving. Self-consistency
// (P_k = p at its corner) makes dmu drop by dp x F_k at corner k and vanish beyond the last
// force: three unknown initial values and three tip conditions, whatever NF is. Every
// response is linear in x_0 and in the direct moment inputs, so one pass carries the
// fundamental matrix Phi (D columns) and two response blocks H0, H1 (3 columns each): a force
// change dF_k acts on every piece proximal to it with the moment (P_k - x) x dF_k, i.e.
// H0 [P_k]x - H1 at or before its corner and Phi_c Phi_ck^{-1} (H0 [P_k]x - H1)_ck beyond.
#pragma once

#include <cmath>
#include <type_traits>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/pcs/sweep.hpp"

namespace ctrforce::pcs {

/// Derivatives of one converged evaluation w.r.t. the stacked inputs v = [F (3 NF, stacked by
/// force); tau0 (n); alpha (n)] and, where asked for, [s (NF): each force's arc length, m],
/// through the fixed point.
struct Tangents {
  Eigen::MatrixXd tau_L;             ///< (n, m) distal torsions
  Eigen::MatrixXd sensors;           ///< (3 NS, m) sensor positions
  Eigen::MatrixXd sensor_rotations;  ///< (3 NS, m) world-frame rotation increments at the sensors
  Eigen::MatrixXd force_points;      ///< (3 NF, m) force-point positions
  /// d xi/dP of the explicit sweep (3 NF, 3 NF), filled by the explicit pass only
  /// (fixed_point_derivative()): I minus it is the Jacobian of the Fig. 3 fixed point.
  Eigen::MatrixXd fixed_point_derivative;
  /// (I - d xi/dP)^{-1} (3 NF, 3 NF): a chord for the fixed point near this evaluation
  /// (filled by PcsModel::tangents(..., with_chord = true)).
  Eigen::MatrixXd fixed_point_inverse;
};

namespace detail {

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

/// Linearisation of advance(R, p, u, l): dphi' = dphi + Mphi du, dp' = dp - [R a]x dphi + Mp du.
struct AdvanceLinearisation {
  Eigen::Matrix<double, 3, 2> Mphi, Mp;
  Eigen::Vector3d Ra;
};

inline AdvanceLinearisation linearise_advance(const Eigen::Matrix3d& R, const Eigen::Vector2d& u, double l) {
  const double k2 = u.squaredNorm(), k = std::sqrt(k2), t = k * l, t2 = t * t;
  // a = A (w x e3) + B e3 and Jl l = l I + A [w]x + C [w]x^2 with w = (ux, uy, 0); Ad = (dA/dk)/k,
  // Bd = (dB/dk)/k. Series below t = 0.1 (the closed forms cancel there), error < 1e-11.
  double A, B, C, Ad, Bd;
  if (t < 0.1) {
    const double t4 = t2 * t2;
    A = l * l * (0.5 - t2 / 24 + t4 / 720);
    B = l * (1 - t2 / 6 + t4 / 120);
    C = l * l * l * (1.0 / 6 - t2 / 120 + t4 / 5040);
    Ad = l * l * l * l * (-1.0 / 12 + t2 / 180 - t4 / 6720);
    Bd = l * l * l * (-1.0 / 3 + t2 / 30 - t4 / 840);
  } else {
    const double s = std::sin(t), c = std::cos(t);
    A = (1 - c) / k2;
    B = s / k;
    C = (l - B) / k2;
    Ad = (l * s / k - 2 * A) / k2;
    Bd = (l * c - B) / k2;
  }
  Eigen::Matrix3d W;
  W << 0, 0, u.y(), 0, 0, -u.x(), -u.y(), u.x(), 0;
  const Eigen::Matrix3d Jl = l * Eigen::Matrix3d::Identity() + A * W + C * W * W;
  AdvanceLinearisation out;
  out.Mphi = R * Jl.leftCols<2>();
  const Eigen::Vector3d perp(u.y(), -u.x(), 0.0);
  Eigen::Matrix<double, 3, 2> Da;
  Da.col(0) = Bd * u.x() * Eigen::Vector3d::UnitZ() + Ad * u.x() * perp + A * Eigen::Vector3d(0, -1, 0);
  Da.col(1) = Bd * u.y() * Eigen::Vector3d::UnitZ() + Ad * u.y() * perp + A * Eigen::Vector3d(1, 0, 0);
  out.Mp = R * Da;
  out.Ra = R * (A * perp + B * Eigen::Vector3d::UnitZ());
  return out;
}

}  // namespace detail

/// NT tubes known at compile time (Eigen::Dynamic: any): the per-piece work is on small
/// matrices, which fixed sizes make several times faster.
/// `self_consistent = false`: the explicit sweep (P held), returning only the chord.
/// `locations`: NF more columns, d/ds_k. Moving force k along the backbone by ds moves its
/// point by t_k ds (t_k the tangent there); its moment about the pieces proximal to it changes
/// by (t_k x F_k) ds and, to first order, nothing else does (the moment of a force vanishes at
/// its own point): a constant moment on those pieces, the H0 response, like a force's.
template <int NT>
Tangents tangents_for(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                      const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P, bool self_consistent, bool locations) {
  constexpr int DR = NT == Eigen::Dynamic ? Eigen::Dynamic : 9 + 2 * NT;
  constexpr int CC = NT == Eigen::Dynamic ? Eigen::Dynamic : 15 + 2 * NT;
  using Block = Eigen::Matrix<double, DR, CC>;
  using Row2 = Eigen::Matrix<double, 2, CC>;
  using Row3 = Eigen::Matrix<double, 3, CC>;
  using RowN = Eigen::Matrix<double, NT, CC>;
  using detail::skew;
  using Eigen::Matrix3d;
  using Eigen::MatrixXd;
  using Eigen::Vector3d;
  const int n = d.robot.tube_count(), nf = d.force_count(), ns = d.sensor_count();
  const int PHI = 0, POS = 3, TH = 6, TAU = 6 + n, MU = 6 + 2 * n, D = 9 + 2 * n, C = D + 6;
  const int K = static_cast<int>(g.pieces.size());
  const double tol = 1e-12 * std::max(1.0, q.beta(0));

  // Corners whose tangents are read: sensors, force points, tube ends.
  std::vector<int> tube_end(static_cast<std::size_t>(n), -1), slot(static_cast<std::size_t>(K + 1), -1);
  for (int j = 0; j < K; ++j)
    for (int i = 0; i < n; ++i)
      if (std::abs(g.pieces[j].s0 + g.pieces[j].len - q.beta(i)) <= tol) tube_end[i] = j + 1;
  std::vector<Block> stored;
  std::vector<Matrix3d> stored_R;  // primal Bishop frame and innermost twist at the stored corners
  std::vector<double> stored_theta1;
  auto want = [&](int c) {
    if (c >= 0 && slot[c] < 0) {
      slot[c] = static_cast<int>(stored.size());
      stored.emplace_back();
      stored_R.emplace_back();
      stored_theta1.push_back(0.0);
    }
  };
  for (int c : g.force_corner) want(c);
  for (int c : g.sensor_corner) want(c);
  for (int c : tube_end) want(c);

  // X = [Phi | H0 | H1] (D, D + 6).
  Block X = Block::Zero(D, C);
  X.leftCols(D).setIdentity();
  std::size_t next_force = 0;
  Eigen::VectorXd theta(n), tau = tau0, tau_piece(n), theta_mid(n), sn(n), cs(n), snm(n), csm(n);
  Matrix3d R = Matrix3d::Identity();
  auto record_and_jump = [&](int c) {
    if (slot[c] >= 0) {
      stored[slot[c]] = X;
      stored_R[slot[c]] = R;
      stored_theta1[slot[c]] = theta(0);
    }
    if (self_consistent)
      points_at(g.force_corner, g.force_order, next_force, c, [&](int k) {
        X.template middleRows<3>(MU) += skew(F.col(k)).lazyProduct(X.template middleRows<3>(POS));
      });
  };

  for (int i = 0; i < n; ++i) theta(i) = q.alpha(i) + (d.robot.tubes[i].length() - q.beta(i)) * tau(i);
  Vector3d p = Vector3d::Zero();
  record_and_jump(0);
  const bool midpoint = d.options.midpoint;
  Row2 U0(2, C), U(2, C);
  Row3 Phih(3, C), Ph(3, C), dm(3, C);
  RowN Thm(n, C), Tp(n, C);
  const DistalLoads loads(g, P, F);
  for (int j = 0; j < K; ++j) {
    const Piece& pc = g.pieces[j];
    const int nt = pc.tube_count;
    const double l = pc.len, h = 0.5 * l;
    const Vector3d& n_sigma = loads.force[static_cast<std::size_t>(j)];
    double S = 0.0;
    for (int i = 0; i < nt; ++i) S += d.EI(i);
    for (int i = 0; i < nt; ++i) {
      sn(i) = std::sin(theta(i));
      cs(i) = std::cos(theta(i));
    }
    const Vector3d m0 = loads.moment_about(static_cast<std::size_t>(j), p);
    const Eigen::Vector2d u0 = bishop_curvature(d, pc, R, m0, sn, cs);
    const Matrix3d Sn = skew(n_sigma);
    // du = (R^T ([m]x dphi + dmu + [n]x dp + direct))_xy / S - sum k_i (c_i, s_i) dtheta_i / S.
    auto curvature_tangent = [&](const Matrix3d& Rc, const Vector3d& m, const auto& dphi, const auto& dpos,
                                 const auto& dth, const Eigen::VectorXd& s_, const Eigen::VectorXd& c_,
                                 const Vector3d& x_direct, Row2& out) {
      dm.noalias() = skew(m).lazyProduct(dphi);
      dm += X.template middleRows<3>(MU);
      dm.noalias() += Sn.lazyProduct(dpos);
      dm.middleCols(D, 3) += Matrix3d::Identity();
      dm.middleCols(D + 3, 3) += skew(x_direct);
      const Eigen::Matrix<double, 2, 3> Rt = Rc.transpose().topRows<2>();
      out.noalias() = Rt.lazyProduct(dm);
      for (int i = 0; i < nt; ++i) {
        const double kk = d.EI(i) * pc.section->precurvature(i);
        out.row(0) -= kk * c_(i) * dth.row(i);
        out.row(1) -= kk * s_(i) * dth.row(i);
      }
      out /= S;
    };
    curvature_tangent(R, m0, X.template middleRows<3>(PHI), X.template middleRows<3>(POS), X.middleRows(TH, n), sn, cs,
                      p, U0);
    Eigen::Vector2d u = u0;
    Vector3d ph = p;
    if (midpoint) {
      const detail::AdvanceLinearisation half = detail::linearise_advance(R, u0, h);
      Phih = X.template middleRows<3>(PHI);
      Phih.noalias() += half.Mphi.lazyProduct(U0);
      Ph = X.template middleRows<3>(POS);
      Ph.noalias() -= skew(half.Ra).lazyProduct(X.template middleRows<3>(PHI));
      Ph.noalias() += half.Mp.lazyProduct(U0);
      Thm = X.middleRows(TH, n) + h * X.middleRows(TAU, n);
      Tp = X.middleRows(TAU, n);
      for (int i = 0; i < nt; ++i) {
        const double rk = d.EI_over_GJ(i) * pc.section->precurvature(i);
        Tp.row(i) +=
            h * rk * ((-sn(i) * u0.x() + cs(i) * u0.y()) * X.row(TH + i) + cs(i) * U0.row(0) + sn(i) * U0.row(1));
      }
      Matrix3d Rh = R;
      advance(Rh, ph, u0, h);
      for (int i = 0; i < nt; ++i) {
        theta_mid(i) = theta(i) + h * tau(i);
        tau_piece(i) = tau(i) + h * torsion_rate(d, pc, i, u0, sn, cs);
        snm(i) = std::sin(theta_mid(i));
        csm(i) = std::cos(theta_mid(i));
      }
      const Vector3d mh = loads.moment_about(static_cast<std::size_t>(j), ph);
      u = bishop_curvature(d, pc, Rh, mh, snm, csm);
      curvature_tangent(Rh, mh, Phih, Ph, Thm, snm, csm, ph, U);
    } else {
      U = U0;
      Thm = X.middleRows(TH, n);
      for (int i = 0; i < nt; ++i) {
        tau_piece(i) = tau(i);
        snm(i) = sn(i);
        csm(i) = cs(i);
      }
    }
    // Full step from the corner: rotation, position, torsion, twist.
    const detail::AdvanceLinearisation full = detail::linearise_advance(R, u, l);
    for (int i = 0; i < nt; ++i) {
      const double rk = d.EI_over_GJ(i) * pc.section->precurvature(i);
      const double c_th = l * rk * (-snm(i) * u.x() + csm(i) * u.y()), c_x = l * rk * csm(i), c_y = l * rk * snm(i);
      if (midpoint)
        X.row(TH + i) += l * Tp.row(i);
      else
        X.row(TH + i) += l * X.row(TAU + i);  // the old tau row: updated below
      X.row(TAU + i) += c_th * Thm.row(i) + c_x * U.row(0) + c_y * U.row(1);
    }
    X.template middleRows<3>(POS).noalias() -= skew(full.Ra).lazyProduct(X.template middleRows<3>(PHI));
    X.template middleRows<3>(POS).noalias() += full.Mp.lazyProduct(U);
    X.template middleRows<3>(PHI).noalias() += full.Mphi.lazyProduct(U);
    // Primal step, exactly as sweep().
    advance(R, p, u, l);
    for (int i = 0; i < nt; ++i) {
      const double rate = torsion_rate(d, pc, i, u, snm, csm);
      tau(i) += l * rate;
      theta(i) += l * tau_piece(i);
    }
    record_and_jump(j + 1);
  }

  if (!self_consistent) {
    // xi_P: a force point moved by dP_k adds -[F_k]x dP_k to the moments proximal to it. The
    // positions at every force corner, stacked, map it on through the fundamental matrices.
    MatrixXd Ypos(3 * nf, D), Ymu(3 * nf, 3);
    for (int r = 0; r < nf; ++r) {
      const Block& Xr = stored[slot[g.force_corner[r]]];
      Ypos.middleRows(3 * r, 3) = Xr.block(POS, 0, 3, D);
      Ymu.middleRows(3 * r, 3) = Xr.block(POS, D, 3, 3);
    }
    Tangents t;
    t.fixed_point_derivative.resize(3 * nf, 3 * nf);
    for (int k = 0; k < nf; ++k) {
      const Block& Xk = stored[slot[g.force_corner[k]]];
      const Matrix3d Sk = skew(F.col(k));
      const MatrixXd Wk = Xk.leftCols(D).partialPivLu().solve(MatrixXd(-Xk.middleCols(D, 3) * Sk));
      auto col = t.fixed_point_derivative.middleCols(3 * k, 3);
      col.noalias() = Ypos * Wk;
      for (int r = 0; r < nf; ++r)
        if (g.force_corner[r] <= g.force_corner[k]) col.middleRows(3 * r, 3).noalias() = -Ymu.middleRows(3 * r, 3) * Sk;
    }
    return t;
  }
  // Tip conditions: dmu = 0 beyond the last force.
  const MatrixXd Phi_end = X.leftCols(D);
  const Eigen::PartialPivLU<Matrix3d> S_lu(Matrix3d(Phi_end.block(MU, MU, 3, 3)));
  MatrixXd E = MatrixXd::Zero(D, 2 * n);  // x_0 per unit tau0_i, alpha_i
  for (int i = 0; i < n; ++i) {
    E(TAU + i, i) = 1.0;
    E(TH + i, i) = d.robot.tubes[i].length() - q.beta(i);
    E(TH + i, n + i) = 1.0;
  }
  const MatrixXd mu0_base = -S_lu.solve(Phi_end.middleRows(MU, 3) * E);
  std::vector<MatrixXd> W(static_cast<std::size_t>(nf)), mu0_force(static_cast<std::size_t>(nf));
  for (int k = 0; k < nf; ++k) {
    const Block& Xk = stored[slot[g.force_corner[k]]];
    const MatrixXd Z = Xk.middleCols(D, 3) * skew(P.col(k)) - Xk.middleCols(D + 3, 3);
    W[k] = Xk.leftCols(D).partialPivLu().solve(Z);
    if (!W[k].allFinite()) throw ConvergenceError("PCS tangents: singular transfer matrix at a force point", 0, 0);
    mu0_force[k] = -S_lu.solve(Phi_end.middleRows(MU, 3) * W[k]);
  }
  // d/ds_k: the constant moment m_k = t_k x F_k on the pieces proximal to force k.
  const int nl = locations ? nf : 0;
  std::vector<Vector3d> moment_s(static_cast<std::size_t>(nl)), tangent_s(static_cast<std::size_t>(nl));
  std::vector<MatrixXd> W_s(static_cast<std::size_t>(nl)), mu0_s(static_cast<std::size_t>(nl));
  for (int k = 0; k < nl; ++k) {
    const int sk = slot[g.force_corner[k]];
    tangent_s[k] = stored_R[sk].col(2);
    moment_s[k] = tangent_s[k].cross(F.col(k));
    W_s[k] = stored[sk].leftCols(D).partialPivLu().solve(MatrixXd(stored[sk].middleCols(D, 3) * moment_s[k]));
    mu0_s[k] = -S_lu.solve(Phi_end.middleRows(MU, 3) * W_s[k]);
  }
  const int m = 3 * nf + 2 * n + nl;
  // Rows `row0..row0+rows` of the state at corner c, per unit input.
  auto block = [&](int c, int row0, int rows, Eigen::Ref<MatrixXd> out) {
    const Block& Xc = stored[slot[c]];
    const MatrixXd CPhi = Xc.block(row0, 0, rows, D);
    for (int k = 0; k < nf; ++k) {
      auto col = out.middleCols(3 * k, 3);
      col.noalias() = CPhi.middleCols(MU, 3) * mu0_force[k];
      if (c <= g.force_corner[k])
        col += Xc.block(row0, D, rows, 3) * skew(P.col(k)) - Xc.block(row0, D + 3, rows, 3);
      else
        col.noalias() += CPhi * W[k];
    }
    out.middleCols(3 * nf, 2 * n).noalias() = CPhi * E + CPhi.middleCols(MU, 3) * mu0_base;
    for (int k = 0; k < nl; ++k) {
      auto col = out.col(3 * nf + 2 * n + k);
      col.noalias() = CPhi.middleCols(MU, 3) * mu0_s[k];
      if (c <= g.force_corner[k])
        col.noalias() += Xc.block(row0, D, rows, 3) * moment_s[k];
      else
        col.noalias() += CPhi * W_s[k];
    }
  };
  Tangents t;
  t.tau_L = MatrixXd::Zero(n, m);
  t.sensors.resize(3 * ns, m);
  t.sensor_rotations.resize(3 * ns, m);
  t.force_points.resize(3 * nf, m);
  for (int i = 0; i < n; ++i)
    if (tube_end[i] >= 0) block(tube_end[i], TAU + i, 1, t.tau_L.middleRows(i, 1));
  Eigen::MatrixXd dtheta1(1, m);
  for (int k = 0; k < ns; ++k) {
    const int c = g.sensor_corner[k];
    block(c, POS, 3, t.sensors.middleRows(3 * k, 3));
    block(c, PHI, 3, t.sensor_rotations.middleRows(3 * k, 3));
    if (d.has_sensor_offsets()) {
      // Tracked point p + Rm o, Rm = R Rz(theta_1): d(Rm o) = dphi x (Rm o) + Rm (e3 x o) dtheta_1.
      block(c, TH, 1, dtheta1);
      const Matrix3d Rm = material_frame(stored_R[slot[c]], stored_theta1[slot[c]]);
      const Vector3d o = d.sensor_offsets.col(k);
      t.sensors.middleRows(3 * k, 3) -= skew(Rm * o) * t.sensor_rotations.middleRows(3 * k, 3);
      t.sensors.middleRows(3 * k, 3).noalias() += (Rm * Vector3d::UnitZ().cross(o)) * dtheta1;
    }
  }
  for (int k = 0; k < nf; ++k) block(g.force_corner[k], POS, 3, t.force_points.middleRows(3 * k, 3));
  for (int k = 0; k < nl; ++k) t.force_points.block(3 * k, 3 * nf + 2 * n + k, 3, 1) += tangent_s[k];  // P_k = p(s_k)
  return t;
}

#if defined(CTRFORCE_COMPILED)
// Each tube count's tangents are compiled once, in their own source (cpp/core/pcs_tangent_*.cpp):
// one instantiation is most of a translation unit's time and memory.
#define CTRFORCE_PCS_TANGENTS_FOR(prefix, NT)                                                                          \
  prefix template Tangents tangents_for<NT>(const Definition&, const Actuation&, const Grid&, const Eigen::Matrix3Xd&, \
                                            const Eigen::VectorXd&, const Eigen::Matrix3Xd&, bool, bool)
CTRFORCE_PCS_TANGENTS_FOR(extern, 1);
CTRFORCE_PCS_TANGENTS_FOR(extern, 2);
CTRFORCE_PCS_TANGENTS_FOR(extern, 3);
CTRFORCE_PCS_TANGENTS_FOR(extern, 4);
CTRFORCE_PCS_TANGENTS_FOR(extern, Eigen::Dynamic);
#endif

template <typename Fn>
Tangents dispatch_tubes(int tubes, Fn&& fn) {
  switch (tubes) {
    case 1: return fn(std::integral_constant<int, 1>{});
    case 2: return fn(std::integral_constant<int, 2>{});
    case 3: return fn(std::integral_constant<int, 3>{});
    case 4: return fn(std::integral_constant<int, 4>{});
    default: return fn(std::integral_constant<int, Eigen::Dynamic>{});
  }
}

/// The tangents at (q, F, tau0) with the converged force points P (3, NF) of that evaluation;
/// `locations`: with the columns d/ds_k.
CTRFORCE_INLINE Tangents tangents(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                                  const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P, bool locations = false);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_TANGENT)
CTRFORCE_INLINE Tangents tangents(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                                  const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P, bool locations) {
  return dispatch_tubes(d.robot.tube_count(), [&](auto nt) {
    return tangents_for<decltype(nt)::value>(d, q, g, F, tau0, P, true, locations);
  });
}
#endif

/// d xi/dP at (q, F, tau0, P) from one explicit tangent pass (P need not be the fixed point).
CTRFORCE_INLINE Eigen::MatrixXd fixed_point_derivative(const Definition& d, const Actuation& q, const Grid& g,
                                                       const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                                       const Eigen::Matrix3Xd& P);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_TANGENT)
CTRFORCE_INLINE Eigen::MatrixXd fixed_point_derivative(const Definition& d, const Actuation& q, const Grid& g,
                                                       const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                                       const Eigen::Matrix3Xd& P) {
  return dispatch_tubes(d.robot.tube_count(),
                        [&](auto nt) { return tangents_for<decltype(nt)::value>(d, q, g, F, tau0, P, false, false); })
      .fixed_point_derivative;
}
#endif

/// (I - d xi/dP)^{-1} at (q, F, tau0, P): a chord for the fixed point near P.
CTRFORCE_INLINE Eigen::MatrixXd fixed_point_chord(const Definition& d, const Actuation& q, const Grid& g,
                                                  const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                                  const Eigen::Matrix3Xd& P);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_TANGENT)
CTRFORCE_INLINE Eigen::MatrixXd fixed_point_chord(const Definition& d, const Actuation& q, const Grid& g,
                                                  const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                                                  const Eigen::Matrix3Xd& P) {
  const Eigen::MatrixXd xi_P = fixed_point_derivative(d, q, g, F, tau0, P);
  return (Eigen::MatrixXd::Identity(xi_P.rows(), xi_P.cols()) - xi_P).partialPivLu().inverse();
}
#endif

}  // namespace ctrforce::pcs
