// An independent stability reference for the tests: the total potential energy of a CTR as a
// functional of its Bishop curvature u_xy(s) and tube twists theta_i(s), discretised on the
// samples of a Cosserat solution, and its Rayleigh-Ritz Hessian on smooth (Legendre) modes.
// It shares nothing with the conjugate-point test but the robot: the base configuration is
// rebuilt from the solution's rotations (matrix logarithm, not the constitutive law), and the
// second variation is a finite-difference Hessian of the energy.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "ctrforce/cosserat.hpp"

namespace ctrforce::test {

class EnergyReference {
 public:
  /// `modes` Legendre polynomials per field (u_x, u_y, theta_1..theta_n).
  EnergyReference(const Robot& robot, const Actuation& q, const Loads& loads, const CosseratResult& eq, int modes = 8)
      : robot_(robot), q_(q), loads_(loads), K_(modes) {
    const int n = robot.tube_count();
    s_ = eq.s;
    const int N = static_cast<int>(s_.size());
    ux_.resize(N - 1);
    uy_.resize(N - 1);
    kappa_.resize(n, N - 1);
    present_.resize(n, N - 1);
    const auto sections = segment(robot, q, loads.breakpoints());
    for (int j = 0; j + 1 < N; ++j) {
      const double h = s_(j + 1) - s_(j);
      // Curvature of the interval from the rotation increment (the Bishop frame has u_z = 0).
      const Eigen::AngleAxisd aa(Eigen::Matrix3d(eq.rotation[j].transpose() * eq.rotation[j + 1]));
      const Eigen::Vector3d u = aa.angle() * aa.axis() / h;
      ux_(j) = u.x();
      uy_(j) = u.y();
      const double mid = 0.5 * (s_(j) + s_(j + 1));
      for (const auto& sec : sections)
        if (mid >= sec.s_begin && mid <= sec.s_end)
          for (int i = 0; i < n; ++i) {
            kappa_(i, j) = sec.precurvature(i);
            present_(i, j) = i < sec.tube_count;
          }
    }
    theta_ = eq.twist;  // NaN where a tube is absent
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < N; ++j)
        if (std::isnan(theta_(i, j))) theta_(i, j) = 0.0;
  }

  int parameter_count() const { return K_ * (2 + robot_.tube_count()); }

  /// Total potential energy (J) of the base configuration plus sum_k c_k (mode k).
  double energy(const Eigen::VectorXd& c) const {
    const int n = robot_.tube_count();
    const int N = static_cast<int>(s_.size());
    const double L = s_(N - 1);
    Eigen::MatrixXd th = theta_;
    for (int i = 0; i < n; ++i) {
      const double b = q_.beta(i);
      const bool transmission = robot_.tubes[i].length() - b > 1e-12;
      for (int j = 0; j < N; ++j) {
        if (s_(j) > b + 1e-12) continue;
        double d = 0.0;
        for (int k = 0; k < K_; ++k) d += c((2 + i) * K_ + k) * legendre(k, 2.0 * s_(j) / b - 1.0);
        th(i, j) += transmission ? d : d * s_(j) / b;  // no transmission: theta_i(0) = alpha_i
      }
    }
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> pos(N);
    pos[0] = p;
    double E = 0.0;
    for (int j = 0; j + 1 < N; ++j) {
      const double h = s_(j + 1) - s_(j);
      const double x = 2.0 * (0.5 * (s_(j) + s_(j + 1))) / L - 1.0;
      double ux = ux_(j), uy = uy_(j);
      for (int k = 0; k < K_; ++k) {
        ux += c(k) * legendre(k, x);
        uy += c(K_ + k) * legendre(k, x);
      }
      for (int i = 0; i < n; ++i) {
        if (!present_(i, j)) continue;
        const double t = 0.5 * (th(i, j) + th(i, j + 1)), ct = std::cos(t), st = std::sin(t);
        const double a = ct * ux + st * uy, b = -st * ux + ct * uy - kappa_(i, j);
        const double uz = (th(i, j + 1) - th(i, j)) / h;
        E += h * 0.5 * (EI(i) * (a * a + b * b) + GJ(i) * uz * uz);
      }
      const Eigen::Vector3d w = h * Eigen::Vector3d(ux, uy, 0.0);
      const Eigen::Matrix3d half =
          Eigen::AngleAxisd(0.5 * w.norm(), w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitZ())
              .toRotationMatrix();
      p += h * (R * half).col(2);  // midpoint rule
      R = R * half * half;
      pos[j + 1] = p;
    }
    for (int i = 0; i < n; ++i) {
      const double lt = robot_.tubes[i].length() - q_.beta(i);
      if (lt > 1e-12) E += 0.5 * GJ(i) * std::pow(th(i, 0) - q_.alpha(i), 2) / lt;
    }
    auto at = [&](double s) {
      int j = 0;
      while (j + 1 < N && s_(j + 1) <= s) ++j;
      if (j + 1 >= N) return pos[N - 1];
      const double t = (s - s_(j)) / (s_(j + 1) - s_(j));
      return Eigen::Vector3d((1 - t) * pos[j] + t * pos[j + 1]);
    };
    for (const auto& f : loads_.point_forces) E -= f.force_world.dot(at(f.s));
    for (const auto& d : loads_.distributed_forces)
      for (int j = 0; j + 1 < N; ++j) {
        const double a = std::max(s_(j), d.s_begin), b = std::min(s_(j + 1), d.s_end);
        if (b > a) E -= (b - a) * d.force_per_length_world.dot(0.5 * (at(a) + at(b)));
      }
    return E;
  }

  /// Central-difference gradient and Hessian at c = 0.
  Eigen::VectorXd gradient() const {
    const int P = parameter_count();
    Eigen::VectorXd g(P), c = Eigen::VectorXd::Zero(P);
    for (int a = 0; a < P; ++a) {
      const double e = step(a);
      c(a) = e;
      const double ep = energy(c);
      c(a) = -e;
      g(a) = (ep - energy(c)) / (2 * e);
      c(a) = 0;
    }
    return g;
  }
  Eigen::MatrixXd hessian() const {
    const int P = parameter_count();
    Eigen::MatrixXd H(P, P);
    Eigen::VectorXd c = Eigen::VectorXd::Zero(P);
    const double E0 = energy(c);
    for (int a = 0; a < P; ++a)
      for (int b = a; b < P; ++b) {
        const double ea = step(a), eb = step(b);
        if (a == b) {
          c(a) = ea;
          const double ep = energy(c);
          c(a) = -ea;
          const double em = energy(c);
          c(a) = 0;
          H(a, a) = (ep - 2 * E0 + em) / (ea * ea);
          continue;
        }
        double sum = 0;
        for (int sa : {1, -1})
          for (int sb : {1, -1}) {
            c(a) = sa * ea;
            c(b) = sb * eb;
            sum += sa * sb * energy(c);
          }
        c(a) = c(b) = 0;
        H(a, b) = H(b, a) = sum / (4 * ea * eb);
      }
    return H;
  }
  /// Smallest eigenvalue of the Hessian with the modes normalised to unit step: its sign is
  /// the Rayleigh-Ritz verdict (negative: unstable).
  double smallest_eigenvalue() const {
    const int P = parameter_count();
    Eigen::MatrixXd H = hessian();
    for (int a = 0; a < P; ++a) {
      H.row(a) *= step(a);
      H.col(a) *= step(a);
    }
    return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(H, Eigen::EigenvaluesOnly).eigenvalues()(0);
  }

 private:
  static double legendre(int k, double x) {
    double p0 = 1.0, p1 = x;
    if (k == 0) return p0;
    for (int m = 1; m < k; ++m) {
      const double p2 = ((2 * m + 1) * x * p1 - m * p0) / (m + 1);
      p0 = p1;
      p1 = p2;
    }
    return p1;
  }
  double step(int a) const { return a < 2 * K_ ? 0.02 : 0.005; }  // curvature (1/m), twist (rad)
  double EI(int i) const { return robot_.tubes[i].bending_stiffness(); }
  double GJ(int i) const { return robot_.tubes[i].torsional_stiffness(); }

  Robot robot_;
  Actuation q_;
  Loads loads_;
  int K_;
  Eigen::VectorXd s_, ux_, uy_;
  Eigen::MatrixXd theta_, kappa_;
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> present_;
};

}  // namespace ctrforce::test
