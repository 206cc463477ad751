// ctrforce — piecewise-constant-strain (PCS) kinematics of externally loaded CTRs (paper
// sec. 3, ref. [32]) and the unloaded torsionally rigid PCC baseline.
//
// Corners: every transition point, every force and sensor location, and `h` equal pieces per
// section. On piece j the Bishop-frame curvature u_B,j = [ux, uy, 0] and each tube's torsion
// tau_i,j are constant. Per piece (from the base):
//   m(s_j)   = sum_{k distal} (p_k - p_j) x f_k                         (paper eq. 1-2)
//   u_B,j,xy = (R_j^T m + sum_i E_i I_i Rz(theta_i,j) u*_i)_xy / sum E_i I_i   (eq. 4)
//   theta_i,j+1 = theta_i,j + tau_i,j l_j                                (eq. 5)
//   tau_i,j+1   = tau_i,j + l_j (E_i I_i / G_i J_i) kappa_i u_ix,j         (eq. 6, see below)
//   g_j+1 = g_j exp(zeta_j l_j), zeta_j = [e3; u_B,j]                    (eq. 8, closed form)
// with theta_i,1 = alpha_i + (L_i - beta_i) tau_i,1 (eq. 7). Eq. 6 is used with the load's
// torsional term folded into the curvature coupling: that is the explicit discretisation of
// Rucker's torsion equation, so PCS converges to the Cosserat model as the pieces shrink.
// The moment needs the force-point positions P, which depend on the moments: the fixed point
// P = xi(q, F, P, tau0) (Fig. 3) is solved by iteration.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/errors.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce {

struct PcsOptions {
  /// Pieces per section (h). Default from the convergence study in BENCHMARKS.md.
  int pieces_per_section = 5;
  /// Force-point fixed point (Fig. 3): stop when positions move less than this (m).
  double fixed_point_tolerance = 1e-9;
  int max_fixed_point_iterations = 200;
  /// Torsion solve (distal torsions = 0): Newton tolerance (1/m) and iteration limit.
  double torsion_tolerance = 1e-9;
  int max_torsion_iterations = 30;
  /// Maximum spacing of returned backbone samples (m); corners are always included.
  double output_spacing = 1e-3;
  /// Evaluate each piece's constant strain at its midpoint (second order in the piece length)
  /// instead of at its proximal corner as in the paper's eq. 4-6 (first order).
  bool midpoint = true;

  void validate() const {
    auto fail = [](const std::string& f, double v, const char* rule) {
      std::ostringstream os;
      os << "PcsOptions: " << f << " = " << v << " " << rule;
      throw InputError(os.str());
    };
    if (pieces_per_section < 1) fail("pieces_per_section", pieces_per_section, "must be >= 1");
    if (!(fixed_point_tolerance > 0)) fail("fixed_point_tolerance", fixed_point_tolerance, "must be > 0");
    if (max_fixed_point_iterations < 1) fail("max_fixed_point_iterations", max_fixed_point_iterations, "must be >= 1");
    if (!(torsion_tolerance > 0)) fail("torsion_tolerance", torsion_tolerance, "must be > 0");
    if (max_torsion_iterations < 1) fail("max_torsion_iterations", max_torsion_iterations, "must be >= 1");
    if (!(output_spacing > 0)) fail("output_spacing", output_spacing, "must be > 0");
  }
};

/// One PCS evaluation. Corner arrays have K columns; `s`/`position` of the dense backbone are
/// filled only when requested.
struct PcsState {
  Eigen::VectorXd tau_L;             ///< (n) distal torsion of each tube, 1/m (paper eq. 10)
  Eigen::Matrix3Xd force_points;     ///< (3, NF) positions of the force locations, m
  Eigen::Matrix3Xd sensor_points;    ///< (3, NS) positions of the sensor locations, m
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();
  int fixed_point_iterations = 0;
  double fixed_point_change = 0.0;   ///< last position update of the fixed point, m
  bool converged = false;
  Eigen::VectorXd s;                 ///< dense backbone samples (if recorded)
  Eigen::Matrix3Xd position;
};

/// Total derivatives of paper eq. 15 at (q, F, tau0), through the P fixed point:
/// tau_L (n) and the sensor positions Y (3 NS) w.r.t. F (3 NF, stacked by force), tau0 (n) and
/// q (2n). Names follow the paper (J_tauF = d chi/dF + Gamma d xi/dF, ...).
struct PcsJacobians {
  Eigen::MatrixXd J_tauF, J_tautau, J_tauq;
  Eigen::MatrixXd J_PF, J_Ptau, J_Pq;   ///< sensor positions Y
  Eigen::MatrixXd Gamma;                ///< d chi/dP (I - d xi/dP)^{-1}, (n, 3 NF)
  /// (I - d xi/dP)^{-1}, (3 NF, 3 NF): a chord for the P fixed point near this point.
  Eigen::MatrixXd fixed_point_inverse;
  /// Total derivatives of the force-point positions P (3 NF) w.r.t. F, tau0 and q: predict P.
  Eigen::MatrixXd J_forcepoints_F, J_forcepoints_tau, J_forcepoints_q;
};

class PcsModel {
 public:
  /// `force_fractions` / `sensor_fractions`: locations as fractions of beta_1, in (0, 1].
  PcsModel(Robot robot, std::vector<double> force_fractions, std::vector<double> sensor_fractions,
           PcsOptions options = {})
      : robot_(std::move(robot)), force_frac_(std::move(force_fractions)), sensor_frac_(std::move(sensor_fractions)),
        options_(options) {
    robot_.validate();
    options_.validate();
    for (const auto* list : {&force_frac_, &sensor_frac_})
      for (double f : *list)
        if (!std::isfinite(f) || f <= 0.0 || f > 1.0)
          throw InputError("PcsModel: location fraction " + Robot::num(f) + " must be in (0, 1]");
    const int n = robot_.tube_count();
    EI_.resize(n);
    EI_over_GJ_.resize(n);
    for (int i = 0; i < n; ++i) {
      EI_(i) = robot_.tubes[i].bending_stiffness();
      EI_over_GJ_(i) = EI_(i) / robot_.tubes[i].torsional_stiffness();
    }
  }

  const Robot& robot() const { return robot_; }
  const PcsOptions& options() const { return options_; }
  int force_count() const { return static_cast<int>(force_frac_.size()); }
  int sensor_count() const { return static_cast<int>(sensor_frac_.size()); }
  const std::vector<double>& force_fractions() const { return force_frac_; }
  const std::vector<double>& sensor_fractions() const { return sensor_frac_; }

  /// The paper's chi and xi (eq. 9) for given force-point positions P (3, NF): no fixed point.
  PcsState explicit_pass(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                         const Eigen::Matrix3Xd& P, bool record = false) const {
    Grid g = grid(q);
    PcsState out;
    pass(q, g, F, tau0, P, false, record, out);
    return out;
  }

  /// PCS shape with the P fixed point solved (Fig. 3). `P_guess` (3, NF) speeds it up, and so
  /// does `chord` = (I - d xi/dP)^{-1} from a nearby PcsJacobians (simplified Newton).
  PcsState evaluate(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                    const Eigen::Matrix3Xd* P_guess = nullptr, bool record = false,
                    const Eigen::MatrixXd* chord = nullptr) const {
    check_inputs(q, F, tau0);
    const Grid g = grid(q);
    return fixed_point(q, g, F, tau0, P_guess, record, chord);
  }

  /// Proximal torsions with vanishing distal torsions (Theorem 1's goal) by damped Newton on
  /// tau0 (in: the guess), then the shape. If that fails under a large load, continues from
  /// the unloaded state in 4, then 16, load steps. Throws ConvergenceError naming the residual.
  PcsState solve(const Actuation& q, const Eigen::Matrix3Xd& F, Eigen::VectorXd& tau0, bool record = true) const {
    check_inputs(q, F, tau0);
    const Grid g = grid(q);
    // Newton differentiates through the fixed point: converge it far below the FD step.
    const double tight = std::min(options_.fixed_point_tolerance, 1e-12);
    Eigen::VectorXd t = tau0;
    PcsState st;
    bool ok = solve_torsion(q, g, F, t, nullptr, tight, st);
    for (int steps : {4, 16}) {
      if (ok || F.isZero(0.0)) break;
      t = tau0;
      ok = true;
      Eigen::Matrix3Xd P;
      for (int i = 0; i <= steps && ok; ++i) {
        ok = solve_torsion(q, g, F * (double(i) / steps), t, i ? &P : nullptr, tight, st);
        P = st.force_points;
      }
    }
    if (!ok) {
      std::ostringstream os;
      os.precision(3);
      os << "PCS torsion solve did not converge: distal torsion " << st.tau_L.lpNorm<Eigen::Infinity>()
         << " 1/m, fixed point change " << st.fixed_point_change << " m; alpha = " << detail::format_vector(q.alpha)
         << ", beta = " << detail::format_vector(q.beta);
      throw ConvergenceError(os.str(), st.tau_L.lpNorm<Eigen::Infinity>(), options_.max_torsion_iterations);
    }
    tau0 = t;
    return record ? fixed_point(q, g, F, tau0, &st.force_points, true, nullptr, tight) : st;
  }

  /// Paper eq. 15 by central differences of the explicit pass (P held fixed) assembled
  /// through the fixed point: Gamma = chi_P (I - xi_P)^{-1}, J_zF = chi_F + Gamma xi_F, ...
  /// `with_q = false` skips J_tauq and J_Pq (left empty). `central = false` uses forward
  /// differences: half the passes, O(h) ~ 1e-6 relative error (enough for observer gains).
  PcsJacobians jacobians(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                         bool with_q = true, bool central = true) const {
    check_inputs(q, F, tau0);
    const int n = robot_.tube_count(), nf = force_count(), ns = sensor_count();
    const PcsState base = evaluate(q, F, tau0);
    const Eigen::Matrix3Xd P = base.force_points;
    const int ny = n + 3 * nf + 3 * ns;  // [chi; xi; Y]
    auto explicit_out = [&](const Actuation& qq, const Eigen::Matrix3Xd& FF, const Eigen::VectorXd& tt,
                            const Eigen::Matrix3Xd& PP) {
      const PcsState s = explicit_pass(qq, FF, tt, PP);
      Eigen::VectorXd y(ny);
      y << s.tau_L, Eigen::Map<const Eigen::VectorXd>(s.force_points.data(), 3 * nf),
          Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 3 * ns);
      return y;
    };
    const Eigen::VectorXd y0 = central ? Eigen::VectorXd() : explicit_out(q, F, tau0, P);
    // Differences scaled so that dividing by 2h gives the derivative in both schemes.
    auto diff = [&](int cols, auto perturbed) {
      Eigen::MatrixXd D(ny, cols);
      for (int c = 0; c < cols; ++c) D.col(c) = central ? Eigen::VectorXd(perturbed(c, +1) - perturbed(c, -1))
                                                        : Eigen::VectorXd(2.0 * (perturbed(c, +1) - y0));
      return D;
    };
    const double hF = 1e-6, hT = 1e-6, hA = 1e-7, hB = 1e-8, hP = 1e-8;
    Eigen::MatrixXd dF = diff(3 * nf, [&](int c, int sg) {
      Eigen::Matrix3Xd FF = F;
      FF.data()[c] += sg * hF;
      return explicit_out(q, FF, tau0, P);
    }) / (2 * hF);
    Eigen::MatrixXd dT = diff(n, [&](int c, int sg) {
      Eigen::VectorXd tt = tau0;
      tt(c) += sg * hT;
      return explicit_out(q, F, tt, P);
    }) / (2 * hT);
    Eigen::MatrixXd dQ = diff(with_q ? 2 * n : 0, [&](int c, int sg) {
      Eigen::VectorXd qq = q.q();
      qq(c) += sg * (c < n ? hA : hB);
      return explicit_out(Actuation::from_q(qq), F, tau0, P);
    });
    for (int c = 0; c < dQ.cols(); ++c) dQ.col(c) /= 2 * (c < n ? hA : hB);
    Eigen::MatrixXd dP = diff(3 * nf, [&](int c, int sg) {
      Eigen::Matrix3Xd PP = P;
      PP.data()[c] += sg * hP;
      return explicit_out(q, F, tau0, PP);
    }) / (2 * hP);
    const Eigen::MatrixXd xi_P = dP.middleRows(n, 3 * nf);
    const Eigen::MatrixXd I_minus = Eigen::MatrixXd::Identity(3 * nf, 3 * nf) - xi_P;
    Eigen::FullPivLU<Eigen::MatrixXd> lu(I_minus);
    if (nf > 0 && lu.rank() < 3 * nf)
      throw ConvergenceError("PCS Jacobians: I - d xi/dP is singular (the fixed point of Fig. 3 is degenerate)", 0, 0);
    PcsJacobians J;
    auto total = [&](const Eigen::MatrixXd& d, Eigen::MatrixXd& Jtau, Eigen::MatrixXd& JY, Eigen::MatrixXd& JP) {
      const Eigen::MatrixXd dPdz = nf ? Eigen::MatrixXd(lu.solve(d.middleRows(n, 3 * nf))) : Eigen::MatrixXd::Zero(0, d.cols());
      JP = dPdz;
      Jtau = d.topRows(n) + (nf ? Eigen::MatrixXd(dP.topRows(n) * dPdz) : Eigen::MatrixXd::Zero(n, d.cols()));
      JY = d.bottomRows(3 * ns) + (nf ? Eigen::MatrixXd(dP.bottomRows(3 * ns) * dPdz) : Eigen::MatrixXd::Zero(3 * ns, d.cols()));
    };
    total(dF, J.J_tauF, J.J_PF, J.J_forcepoints_F);
    total(dT, J.J_tautau, J.J_Ptau, J.J_forcepoints_tau);
    if (with_q) total(dQ, J.J_tauq, J.J_Pq, J.J_forcepoints_q);
    J.fixed_point_inverse = nf ? Eigen::MatrixXd(lu.inverse()) : Eigen::MatrixXd::Zero(0, 0);
    J.Gamma = dP.topRows(n) * J.fixed_point_inverse;
    return J;
  }

  /// Unloaded, torsionally rigid piecewise-constant-curvature shape (the paper's PCC baseline):
  /// one circular arc per section with the stiffness-weighted curvature at theta_i = alpha_i.
  PcsState pcc(const Actuation& q, bool record = true) const {
    q.validate(robot_);
    PcsOptions one = options_;
    one.pieces_per_section = 1;
    const PcsModel coarse(robot_, force_frac_, sensor_frac_, one);
    const Grid g = coarse.grid(q);
    PcsState out;
    coarse.pass(q, g, Eigen::Matrix3Xd::Zero(3, force_count()), Eigen::VectorXd::Zero(robot_.tube_count()),
                Eigen::Matrix3Xd::Zero(3, force_count()), true, record, out);
    out.converged = true;
    return out;
  }

 private:
  struct Piece {
    double s0 = 0, len = 0;
    int tube_count = 0;
    const Section* section = nullptr;
  };
  struct Grid {
    std::vector<Section> sections;
    std::vector<Piece> pieces;
    std::vector<double> force_s, sensor_s;
    std::vector<int> force_corner, sensor_corner;  // corner index (end of piece c-1; 0 = base)
  };

  void check_inputs(const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0) const {
    q.validate(robot_);
    if (F.cols() != force_count())
      throw InputError("PCS: expected " + std::to_string(force_count()) + " forces, got " + std::to_string(F.cols()));
    if (tau0.size() != robot_.tube_count())
      throw InputError("PCS: expected " + std::to_string(robot_.tube_count()) + " proximal torsions, got " +
                       std::to_string(tau0.size()));
    if (!F.allFinite() || !tau0.allFinite()) throw InputError("PCS: non-finite force or torsion");
  }

  Grid grid(const Actuation& q) const {
    Grid g;
    const double L = q.robot_length();
    std::vector<double> extra;
    for (double f : force_frac_) g.force_s.push_back(f * L);
    for (double f : sensor_frac_) g.sensor_s.push_back(f * L);
    extra.insert(extra.end(), g.force_s.begin(), g.force_s.end());
    extra.insert(extra.end(), g.sensor_s.begin(), g.sensor_s.end());
    g.sections = segment(robot_, q, extra);
    for (const Section& sec : g.sections) {
      const int h = options_.pieces_per_section;
      for (int k = 0; k < h; ++k)
        g.pieces.push_back({sec.s_begin + sec.length() * k / h, sec.length() / h, sec.tube_count, nullptr});
    }
    // Section pointers after the vector stopped growing.
    std::size_t p = 0;
    for (const Section& sec : g.sections)
      for (int k = 0; k < options_.pieces_per_section; ++k) g.pieces[p++].section = &sec;
    auto corner_of = [&](double s) {
      int best = 0;
      double d = std::abs(s);
      double c = 0;
      for (std::size_t j = 0; j < g.pieces.size(); ++j) {
        c = g.pieces[j].s0 + g.pieces[j].len;
        if (std::abs(c - s) < d) {
          d = std::abs(c - s);
          best = static_cast<int>(j) + 1;
        }
      }
      return best;
    };
    for (double s : g.force_s) g.force_corner.push_back(corner_of(s));
    for (double s : g.sensor_s) g.sensor_corner.push_back(corner_of(s));
    return g;
  }

  /// Damped Newton on tau0 for tau_L = 0 at fixed (q, F); `st` holds the last state. True if
  /// the distal torsions and the fixed point converged.
  bool solve_torsion(const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F, Eigen::VectorXd& tau0,
                     const Eigen::Matrix3Xd* P_guess, double tight, PcsState& st) const {
    const int n = robot_.tube_count();
    st = fixed_point(q, g, F, tau0, P_guess, false, nullptr, tight);
    for (int it = 0; it < options_.max_torsion_iterations && st.converged; ++it) {
      const double r = st.tau_L.lpNorm<Eigen::Infinity>();
      if (r <= options_.torsion_tolerance) break;
      Eigen::MatrixXd J(n, n);
      for (int i = 0; i < n; ++i) {
        Eigen::VectorXd tp = tau0;
        const double h = 1e-6 * std::max(1.0, std::abs(tau0(i)));
        tp(i) += h;
        J.col(i) = (fixed_point(q, g, F, tp, &st.force_points, false, nullptr, tight).tau_L - st.tau_L) / h;
      }
      const Eigen::VectorXd step = J.fullPivLu().solve(st.tau_L);
      PcsState trial;
      Eigen::VectorXd next = tau0;
      for (int ls = 0; ls < 8; ++ls) {  // backtrack while the distal torsion grows
        next = tau0 - std::ldexp(1.0, -ls) * step;
        trial = fixed_point(q, g, F, next, &st.force_points, false, nullptr, tight);
        if (trial.converged && trial.tau_L.allFinite() && trial.tau_L.lpNorm<Eigen::Infinity>() < r) break;
      }
      if (!trial.converged || !trial.tau_L.allFinite()) return false;
      tau0 = next;
      st = trial;
    }
    return st.converged && st.tau_L.lpNorm<Eigen::Infinity>() <= 10 * options_.torsion_tolerance;
  }

  /// The P fixed point from `P_guess`; if that start fails (under large loads a guess can lie
  /// outside the basin of the solution), once more from the unloaded shape.
  PcsState fixed_point(const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                       const Eigen::Matrix3Xd* P_guess, bool record, const Eigen::MatrixXd* chord = nullptr,
                       double tolerance = -1.0) const {
    PcsState st = fixed_point_from(q, g, F, tau0, P_guess, record, chord, tolerance);
    if (st.converged || !P_guess) return st;
    PcsState cold = fixed_point_from(q, g, F, tau0, nullptr, record, nullptr, tolerance);
    cold.fixed_point_iterations += st.fixed_point_iterations;
    return cold.converged ? cold : st;
  }

  PcsState fixed_point_from(const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                            const Eigen::Matrix3Xd* P_guess, bool record, const Eigen::MatrixXd* chord,
                            double tolerance) const {
    const double tol_P = tolerance > 0 ? tolerance : options_.fixed_point_tolerance;
    PcsState out;
    Eigen::Matrix3Xd P;
    if (P_guess && P_guess->cols() == force_count()) {
      P = *P_guess;
    } else {  // start from the unloaded shape
      pass(q, g, Eigen::Matrix3Xd::Zero(3, force_count()), tau0, Eigen::Matrix3Xd::Zero(3, force_count()), false,
           false, out);
      P = out.force_points;
    }
    if (force_count() == 0 || F.isZero(0.0)) {
      pass(q, g, F, tau0, P, false, record, out);
      out.converged = true;
      return out;
    }
    // Iterate P <- P + K (xi(P) - P) while it contracts: K = chord if given (simplified Newton),
    // else I (plain iteration, Fig. 3). Then damped Newton on G(P) = xi(P) - P (large loads
    // make xi_P expansive).
    const int nf3 = 3 * force_count();
    const bool use_chord = chord && chord->rows() == nf3 && chord->cols() == nf3;
    Eigen::MatrixXd K = use_chord ? *chord : Eigen::MatrixXd();  // ~ (I - xi_P)^{-1}, Broyden-updated
    Eigen::VectorXd g_prev, s_prev;
    double previous = std::numeric_limits<double>::infinity();
    int it = 0;
    for (; it < options_.max_fixed_point_iterations; ++it) {
      pass(q, g, F, tau0, P, false, false, out);
      out.fixed_point_change = (out.force_points - P).colwise().norm().maxCoeff();
      if (!std::isfinite(out.fixed_point_change)) break;
      if (out.fixed_point_change <= tol_P) {
        P = out.force_points;
        out.converged = true;
        ++it;
        break;
      }
      // Not contracting: switch to Newton. Broyden steps on a chord may start slowly (a stale
      // chord); plain iteration must contract by half.
      if (out.fixed_point_change > (use_chord ? 1.0 : 0.5) * previous) break;
      previous = out.fixed_point_change;
      if (use_chord) {
        const Eigen::Matrix3Xd d = out.force_points - P;
        const Eigen::VectorXd gk = Eigen::Map<const Eigen::VectorXd>(d.data(), nf3);  // G(P) = xi(P) - P
        if (it > 0) {
          // Broyden update of K = -J_G^{-1} (Sherman-Morrison): K s-secant with y = G_k - G_{k-1}.
          const Eigen::VectorXd y = gk - g_prev, Ky = K * y;
          const double denom = s_prev.dot(Ky);
          if (std::abs(denom) > 1e-300) K -= (s_prev + Ky) * (s_prev.transpose() * K) / denom;
        }
        s_prev = K * gk;
        g_prev = gk;
        P += Eigen::Map<const Eigen::Matrix3Xd>(s_prev.data(), 3, force_count());
      } else {
        P = out.force_points;
      }
    }
    for (; !out.converged && it < options_.max_fixed_point_iterations; ++it) {
      auto G = [&](const Eigen::Matrix3Xd& PP, PcsState& st) {
        pass(q, g, F, tau0, PP, false, false, st);
        Eigen::Matrix3Xd d = st.force_points - PP;
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(d.data(), nf3));
      };
      PcsState tmp;
      const Eigen::VectorXd g0 = G(P, out);
      Eigen::MatrixXd JG(nf3, nf3);
      for (int c = 0; c < nf3; ++c) {
        Eigen::Matrix3Xd PP = P;
        PP.data()[c] += 1e-7;
        JG.col(c) = (G(PP, tmp) - g0) / 1e-7;
      }
      const Eigen::VectorXd dP = -JG.fullPivLu().solve(g0);
      double t = 1.0;
      Eigen::Matrix3Xd Pn;
      for (int ls = 0; ls < 10; ++ls, t *= 0.5) {
        Pn = P + t * Eigen::Map<const Eigen::Matrix3Xd>(dP.data(), 3, force_count());
        if (G(Pn, tmp).norm() < (1 - 1e-4 * t) * g0.norm()) break;
      }
      out.fixed_point_change = (Pn - P).colwise().norm().maxCoeff();
      P = Pn;
      if (out.fixed_point_change <= tol_P || G(P, out).norm() <= tol_P) {
        out.converged = true;
        ++it;
        break;
      }
    }
    out.fixed_point_iterations = it;
    const bool conv = out.converged;
    const int its = out.fixed_point_iterations;
    const double change = out.fixed_point_change;
    if (record) pass(q, g, F, tau0, P, false, true, out);
    out.converged = conv;
    out.fixed_point_iterations = its;
    out.fixed_point_change = change;
    return out;
  }

  /// One sweep base -> tip. `rigid`: torsion frozen (theta_i = alpha_i), for PCC.
  void pass(const Actuation& q, const Grid& g, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
            const Eigen::Matrix3Xd& P, bool rigid, bool record, PcsState& out) const {
    const int n = robot_.tube_count(), nf = force_count();
    Eigen::VectorXd theta(n), tau = rigid ? Eigen::VectorXd::Zero(n) : tau0;
    for (int i = 0; i < n; ++i) theta(i) = q.alpha(i) + (robot_.tubes[i].length() - q.beta(i)) * tau(i);  // eq. 7
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    out.tau_L.resize(n);
    out.force_points.resize(3, nf);
    out.sensor_points.resize(3, sensor_count());
    std::vector<double> rs;
    std::vector<Eigen::Vector3d> rp;
    if (record) {
      rs.push_back(0.0);
      rp.push_back(p);
    }
    auto at_corner = [&](int corner) {
      for (int k = 0; k < nf; ++k)
        if (g.force_corner[k] == corner) out.force_points.col(k) = p;
      for (int k = 0; k < sensor_count(); ++k)
        if (g.sensor_corner[k] == corner) out.sensor_points.col(k) = p;
    };
    at_corner(0);
    const double tol = 1e-12 * std::max(1.0, q.beta(0));
    Eigen::VectorXd tau_piece(n), theta_mid(n), sn(n), cs(n);  // per-piece work, allocated once
    for (std::size_t j = 0; j < g.pieces.size(); ++j) {
      const Piece& pc = g.pieces[j];
      // Moment of the distal forces about a point (eq. 1): sum (p_k - p) x f_k, and the
      // curvature it bends the tube stack to (eq. 4), in the Bishop frame; sn/cs hold
      // sin/cos of the twist angles the curvature is evaluated at.
      auto trig = [&](const Eigen::VectorXd& th) {
        for (int i = 0; i < pc.tube_count; ++i) {
          sn(i) = std::sin(th(i));
          cs(i) = std::cos(th(i));
        }
      };
      auto curvature = [&](const Eigen::Matrix3d& Rc, const Eigen::Vector3d& pcur) {
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        for (int k = 0; k < nf; ++k)
          if (g.force_s[k] > pc.s0 + tol) m += (P.col(k) - pcur).cross(F.col(k));
        const Eigen::Vector3d mB = Rc.transpose() * m;
        double ux = mB.x(), uy = mB.y(), sumEI = 0.0;
        for (int i = 0; i < pc.tube_count; ++i) {
          const double kk = EI_(i) * pc.section->precurvature(i);
          ux -= kk * sn(i);
          uy += kk * cs(i);
          sumEI += EI_(i);
        }
        return Eigen::Vector2d(ux / sumEI, uy / sumEI);
      };
      auto dtau = [&](int i, const Eigen::Vector2d& u) {  // Rucker's torsion equation
        return EI_over_GJ_(i) * pc.section->precurvature(i) * (cs(i) * u.x() + sn(i) * u.y());
      };
      const double l = pc.len;
      trig(theta);
      Eigen::Vector2d u = curvature(R, p);
      for (int i = 0; i < pc.tube_count; ++i) tau_piece(i) = tau(i);
      if (options_.midpoint) {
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
        const int sub = std::max(1, static_cast<int>(std::ceil(l / options_.output_spacing - 1e-9)));
        for (int k = 1; k < sub; ++k) {
          Eigen::Matrix3d Rs = R;
          Eigen::Vector3d ps = p;
          advance(Rs, ps, u, l * k / sub);
          rp.push_back(ps);
          rs.push_back(pc.s0 + l * k / sub);
        }
      }
      advance(R, p, u, l);  // g_j+1 = g_j exp(zeta_j l_j), eq. 8
      if (!rigid)            // eq. 5-6 (midpoint variant: strain and torsion at the piece middle)
        for (int i = 0; i < pc.tube_count; ++i) {
          tau(i) += l * dtau(i, u);  // sn/cs are at theta_mid (midpoint) or theta (paper)
          theta(i) += l * tau_piece(i);
        }
      const double s_end = pc.s0 + l;
      for (int i = 0; i < n; ++i)
        if (std::abs(s_end - q.beta(i)) <= tol) out.tau_L(i) = tau(i);
      at_corner(static_cast<int>(j) + 1);
      if (record) {
        rs.push_back(s_end);
        rp.push_back(p);
      }
    }
    out.tip = p;
    if (record) {
      out.s = Eigen::Map<const Eigen::VectorXd>(rs.data(), static_cast<Eigen::Index>(rs.size()));
      out.position.resize(3, static_cast<Eigen::Index>(rp.size()));
      for (std::size_t k = 0; k < rp.size(); ++k) out.position.col(static_cast<Eigen::Index>(k)) = rp[k];
    }
  }

  /// Constant-strain step of length l: arc of Bishop curvature (ux, uy, 0), closed-form
  /// SE(3) exponential with linear strain e3.
  static void advance(Eigen::Matrix3d& R, Eigen::Vector3d& p, const Eigen::Vector2d& u, double l) {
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

  Robot robot_;
  std::vector<double> force_frac_, sensor_frac_;
  PcsOptions options_;
  Eigen::VectorXd EI_, EI_over_GJ_;
};

/// PCS shape under point loads (torsion solved so the distal torsions vanish). PCS models point
/// forces only (paper assumption A3): distributed loads are an InputError.
inline PcsState pcs_shape(const Robot& robot, const Actuation& q, const Loads& loads, const PcsOptions& options = {}) {
  q.validate(robot);
  loads.validate(q.robot_length());
  if (!loads.distributed_forces.empty())
    throw InputError("model pcs: distributed forces are not supported (paper assumption A3: point forces only); "
                     "use model cosserat");
  std::vector<double> fractions;
  Eigen::Matrix3Xd F(3, static_cast<Eigen::Index>(loads.point_forces.size()));
  for (std::size_t k = 0; k < loads.point_forces.size(); ++k) {
    if (!(loads.point_forces[k].s > 0.0))
      throw InputError("model pcs: point force " + std::to_string(k + 1) + " at s = 0 acts on the base (no effect)");
    fractions.push_back(loads.point_forces[k].s / q.robot_length());
    F.col(static_cast<Eigen::Index>(k)) = loads.point_forces[k].force_world;
  }
  PcsModel model(robot, fractions, {}, options);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.tube_count());
  return model.solve(q, F, tau0, true);
}

/// The unloaded, torsionally rigid PCC baseline; loads are an InputError (it has none).
inline PcsState pcc_shape(const Robot& robot, const Actuation& q, const Loads& loads = {}, const PcsOptions& options = {}) {
  if (!loads.empty())
    throw InputError("model pcc is the unloaded, torsionally rigid baseline: it takes no loads (use pcs or cosserat)");
  return PcsModel(robot, {}, {}, options).pcc(q);
}

}  // namespace ctrforce
