// ctrforce — one PCS sweep from the base to the tip (paper eq. 1-8) for given force-point
// positions P: the paper's chi and xi (eq. 9). Per piece j:
//   m(s_j)   = sum_{k distal} (p_k - p_j) x f_k                         (paper eq. 1-2)
//   u_B,j,xy = (R_j^T m + sum_i E_i I_i Rz(theta_i,j) u*_i)_xy / sum E_i I_i   (eq. 4)
//   theta_i,j+1 = theta_i,j + tau_i,j l_j                                (eq. 5)
//   tau_i,j+1   = tau_i,j + l_j (E_i I_i / G_i J_i) kappa_i u_ix,j         (eq. 6, Rucker's form)
//   g_j+1 = g_j exp(zeta_j l_j), zeta_j = [e3; u_B,j]                    (eq. 8, closed form)
// with theta_i,1 = alpha_i + (L_i - beta_i) tau_i,1 (eq. 7).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/core/config.hpp"
#include "ctrforce/pcs/grid.hpp"

namespace ctrforce::pcs {

/// Constant-strain step of length l: arc of Bishop curvature (ux, uy, 0), closed-form SE(3)
/// exponential with linear strain e3.
inline void advance(Eigen::Matrix3d& R, Eigen::Vector3d& p, const Eigen::Vector2d& u, double l) {
  const double k = u.norm(), th = k * l;
  double a, b;  // a = (1 - cos kl)/k^2, b = sin(kl)/k
  if (th < 1e-4) {
    a = l * l / 2 * (1 - th * th / 12);
    b = l * (1 - th * th / 6);
  } else {
    a = (1 - std::cos(th)) / (k * k);
    b = std::sin(th) / k;
  }
  p += R * Eigen::Vector3d(a * u.y(), -a * u.x(), b);
  Eigen::Matrix3d W;
  W << 0, 0, u.y(), 0, 0, -u.x(), -u.y(), u.x(), 0;
  R = R * (Eigen::Matrix3d::Identity() + b * W + a * W * W);
}

/// The forces distal to each piece as running sums (paper eq. 1): per piece j, the sum of
/// F_k and of P_k x F_k over the forces beyond it, so that the moment about x is
/// m_j(x) = sum (P_k - x) x F_k = moment[j] - x x force[j]: O(NF + pieces) per sweep, not their
/// product. A force at corner c acts on the pieces before it (j < c).
struct DistalLoads {
  std::vector<Eigen::Vector3d> force, moment;

  DistalLoads(const Grid& g, const Eigen::Matrix3Xd& P, const Eigen::Matrix3Xd& F);
  Eigen::Vector3d moment_about(std::size_t piece, const Eigen::Vector3d& x) const {
    return moment[piece] - x.cross(force[piece]);
  }
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_SWEEP)
CTRFORCE_INLINE DistalLoads::DistalLoads(const Grid& g, const Eigen::Matrix3Xd& P, const Eigen::Matrix3Xd& F) {
  const std::size_t K = g.pieces.size();
  force.assign(K + 1, Eigen::Vector3d::Zero());
  moment.assign(K + 1, Eigen::Vector3d::Zero());
  for (Eigen::Index k = 0; k < F.cols(); ++k) {
    const int c = g.force_corner[static_cast<std::size_t>(k)];
    if (c < 1) continue;  // at the base: acts on no piece
    force[static_cast<std::size_t>(c - 1)] += F.col(k);
    moment[static_cast<std::size_t>(c - 1)] += P.col(k).cross(F.col(k));
  }
  for (std::size_t j = K; j-- > 0;) {
    force[j] += force[j + 1];
    moment[j] += moment[j + 1];
  }
}
#endif  // CTRFORCE_DEFINE_PCS_SWEEP

/// Calls `fn(index)` for the points (forces or sensors) at corner `c`; corners are visited in
/// increasing order and `next` keeps the place in `order` (Grid::force_order / sensor_order).
template <typename Fn>
void points_at(const std::vector<int>& corner, const std::vector<int>& order, std::size_t& next, int c, Fn&& fn) {
  for (; next < order.size() && corner[static_cast<std::size_t>(order[next])] <= c; ++next)
    if (corner[static_cast<std::size_t>(order[next])] == c) fn(order[next]);
}

/// The Bishop curvature the stack bends to under moment m at orientation R (paper eq. 4);
/// sn/cs: sin/cos of the tubes' twist angles.
inline Eigen::Vector2d bishop_curvature(const Definition& d, const Piece& pc, const Eigen::Matrix3d& R,
                                        const Eigen::Vector3d& m, const Eigen::VectorXd& sn,
                                        const Eigen::VectorXd& cs) {
  const Eigen::Vector3d mB = R.transpose() * m;
  double ux = mB.x(), uy = mB.y(), sumEI = 0.0;
  for (int i = 0; i < pc.tube_count; ++i) {
    const double kk = d.EI(i) * pc.section->precurvature(i);
    ux -= kk * sn(i);
    uy += kk * cs(i);
    sumEI += d.EI(i);
  }
  return Eigen::Vector2d(ux / sumEI, uy / sumEI);
}

/// Rucker's torsion equation: d tau_i / ds at Bishop curvature u.
inline double torsion_rate(const Definition& d, const Piece& pc, int i, const Eigen::Vector2d& u,
                           const Eigen::VectorXd& sn, const Eigen::VectorXd& cs) {
  return d.EI_over_GJ(i) * pc.section->precurvature(i) * (cs(i) * u.x() + sn(i) * u.y());
}

/// One sweep base -> tip. `rigid`: torsion frozen (theta_i = alpha_i), for PCC. `record`:
/// dense samples at most options.output_spacing apart.
CTRFORCE_INLINE void sweep(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                           const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P, bool rigid, bool record,
                           PcsState& out);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_SWEEP)
CTRFORCE_INLINE void sweep(const Definition& d, const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F,
                           const Eigen::VectorXd& tau0, const Eigen::Matrix3Xd& P, bool rigid, bool record,
                           PcsState& out) {
  const int n = d.robot.tube_count(), nf = d.force_count(), ns = d.sensor_count();
  Eigen::VectorXd theta(n), tau = rigid ? Eigen::VectorXd::Zero(n) : tau0;
  for (int i = 0; i < n; ++i) theta(i) = q.alpha(i) + (d.robot.tubes[i].length() - q.beta(i)) * tau(i);  // eq. 7
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  out.tau_L.resize(n);
  out.force_points.resize(3, nf);
  out.force_tangents.resize(3, nf);
  out.sensor_points.resize(3, ns);
  out.sensor_frames.resize(3, 3 * ns);
  std::vector<double> rs;
  std::vector<Eigen::Vector3d> rp;
  std::vector<Eigen::Matrix3d> rR;
  auto keep = [&](double s, const Eigen::Vector3d& ps, const Eigen::Matrix3d& Rs) {
    rs.push_back(s);
    rp.push_back(ps);
    rR.push_back(Rs);
  };
  if (record) keep(0.0, p, R);
  std::size_t next_force = 0, next_sensor = 0;
  auto at_corner = [&](int corner) {
    points_at(g.force_corner, g.force_order, next_force, corner, [&](int k) {
      out.force_points.col(k) = p;
      out.force_tangents.col(k) = R.col(2);
    });
    points_at(g.sensor_corner, g.sensor_order, next_sensor, corner, [&](int k) {
      out.sensor_points.col(k) = p;
      if (d.has_sensor_offsets()) out.sensor_points.col(k) += material_frame(R, theta(0)) * d.sensor_offsets.col(k);
      out.sensor_frames.middleCols<3>(3 * k) = R;
    });
  };
  at_corner(0);
  const DistalLoads loads(g, P, F);
  const double tol = 1e-12 * std::max(1.0, q.beta(0));
  const bool midpoint = d.options.midpoint;
  Eigen::VectorXd tau_piece(n), theta_mid(n), sn(n), cs(n);  // per-piece work, allocated once
  for (std::size_t j = 0; j < g.pieces.size(); ++j) {
    const Piece& pc = g.pieces[j];
    // sn/cs: sin/cos of the twist angles the curvature is evaluated at.
    auto trig = [&](const Eigen::VectorXd& th) {
      for (int i = 0; i < pc.tube_count; ++i) {
        sn(i) = std::sin(th(i));
        cs(i) = std::cos(th(i));
      }
    };
    auto curvature = [&](const Eigen::Matrix3d& Rc, const Eigen::Vector3d& pcur) {
      return bishop_curvature(d, pc, Rc, loads.moment_about(j, pcur), sn, cs);
    };
    auto dtau = [&](int i, const Eigen::Vector2d& u) { return torsion_rate(d, pc, i, u, sn, cs); };
    const double l = pc.len;
    trig(theta);
    Eigen::Vector2d u = curvature(R, p);
    for (int i = 0; i < pc.tube_count; ++i) tau_piece(i) = tau(i);
    if (midpoint) {
      Eigen::Matrix3d Rh = R;
      Eigen::Vector3d ph = p;
      advance(Rh, ph, u, 0.5 * l);
      for (int i = 0; i < pc.tube_count; ++i) {
        theta_mid(i) = rigid ? theta(i) : theta(i) + 0.5 * l * tau(i);
        if (!rigid) tau_piece(i) = tau(i) + 0.5 * l * dtau(i, u);
      }
      trig(theta_mid);
      u = curvature(Rh, ph);
    }
    if (record) {
      const int sub = std::max(1, static_cast<int>(std::ceil(l / d.options.output_spacing - 1e-9)));
      for (int k = 1; k < sub; ++k) {
        Eigen::Matrix3d Rs = R;
        Eigen::Vector3d ps = p;
        advance(Rs, ps, u, l * k / sub);
        keep(pc.s0 + l * k / sub, ps, Rs);
      }
    }
    advance(R, p, u, l);  // g_j+1 = g_j exp(zeta_j l_j), eq. 8
    if (!rigid)           // eq. 5-6 (midpoint variant: strain and torsion at the piece middle)
      for (int i = 0; i < pc.tube_count; ++i) {
        tau(i) += l * dtau(i, u);  // sn/cs are at theta_mid (midpoint) or theta (paper)
        theta(i) += l * tau_piece(i);
      }
    const double s_end = pc.s0 + l;
    for (int i = 0; i < n; ++i)
      if (std::abs(s_end - q.beta(i)) <= tol) out.tau_L(i) = tau(i);
    at_corner(static_cast<int>(j) + 1);
    if (record) keep(s_end, p, R);
  }
  out.tip = p;
  if (record) {
    out.s = Eigen::Map<const Eigen::VectorXd>(rs.data(), static_cast<Eigen::Index>(rs.size()));
    out.position.resize(3, static_cast<Eigen::Index>(rp.size()));
    for (std::size_t k = 0; k < rp.size(); ++k) out.position.col(static_cast<Eigen::Index>(k)) = rp[k];
    out.rotation = std::move(rR);
  }
}
#endif

}  // namespace ctrforce::pcs
