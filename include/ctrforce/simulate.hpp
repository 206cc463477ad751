// ctrforce — simulated tracker logs with Cosserat ground truth (the paper's sec. 5 scenarios).
#pragma once

#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/cosserat.hpp"
#include "ctrforce/errors.hpp"
#include "ctrforce/loads.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce {

/// One load of a scenario; forces in the base frame (N), per length (N/m).
struct LoadSpec {
  enum class Kind { Tip, Wiener, Sinusoid, Ramp, Distributed, Mass };
  Kind kind = Kind::Tip;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();      ///< tip / start value / mean (N)
  Eigen::Vector3d force_end = Eigen::Vector3d::Zero();  ///< ramp end value (N)
  Eigen::Vector3d amplitude = Eigen::Vector3d::Zero();  ///< sinusoid amplitude (N)
  double period = 1.0;                                  ///< sinusoid period (s)
  double sigma = 0.0;                                   ///< Wiener: N / sqrt(s) (paper eq. 11)
  unsigned seed = 1;
  double s_begin_fraction = 0.0, s_end_fraction = 1.0;  ///< distributed: interval, fractions of beta_1
  Eigen::Vector3d per_length = Eigen::Vector3d::Zero(); ///< distributed (N/m)
  double mass = 0.0;                                    ///< hung mass at the tip (kg)
  Eigen::Vector3d gravity = Eigen::Vector3d(-9.81, 0, 0);  ///< m/s^2, base frame (paper: weight along -x)
};

/// A simulation: actuator path, loads, sensors, tracker noise.
struct Scenario {
  std::string name;
  /// Actuator path: piecewise linear through `waypoints` (each q = [alpha; beta], 2n) over
  /// `samples` samples in total; or, if `step` is set, from waypoints[0] to waypoints[1] in
  /// per-sample increments `step` (the paper's Table 3), each joint stopping at its end value.
  std::vector<Eigen::VectorXd> waypoints;
  int samples = 100;
  Eigen::VectorXd step;
  double dt = 0.01;  ///< s
  std::vector<LoadSpec> loads;
  std::vector<double> sensors{1.0};
  double noise_rms = 0.0;  ///< m, RMS of the 3-D position error per sensor
  unsigned noise_seed = 1;

  void validate(const Robot& robot, const std::string& source = "scenario") const {
    const int n2 = 2 * robot.tube_count();
    if (waypoints.size() < 2) throw InputError(source + ": path needs at least 2 waypoints");
    for (std::size_t k = 0; k < waypoints.size(); ++k) {
      if (waypoints[k].size() != n2)
        throw InputError(source + ": waypoint " + std::to_string(k + 1) + " has " + std::to_string(waypoints[k].size()) +
                         " values, expected " + std::to_string(n2) + " (alpha_1..alpha_n, beta_1..beta_n)");
      Actuation::from_q(waypoints[k]).validate(robot, source + ": waypoint " + std::to_string(k + 1));
    }
    if (step.size() && step.size() != n2) throw InputError(source + ": step has " + std::to_string(step.size()) + " values, expected " + std::to_string(n2));
    if (step.size() && waypoints.size() != 2) throw InputError(source + ": step needs exactly 2 waypoints (start, end)");
    if (!step.size() && samples < 2) throw InputError(source + ": samples = " + std::to_string(samples) + " must be >= 2");
    if (!(dt > 0) || !std::isfinite(dt)) throw InputError(source + ": dt must be > 0");
    if (!(noise_rms >= 0) || !std::isfinite(noise_rms)) throw InputError(source + ": noise_rms must be >= 0");
    if (sensors.empty()) throw InputError(source + ": sensors: need at least one sensor fraction");
    for (double f : sensors)
      if (!(f > 0 && f <= 1)) throw InputError(source + ": sensor fraction " + Robot::num(f) + " must be in (0, 1]");
    for (std::size_t k = 0; k < loads.size(); ++k) {
      const auto& l = loads[k];
      const std::string w = source + ": load " + std::to_string(k + 1);
      if (l.kind == LoadSpec::Kind::Sinusoid && !(l.period > 0)) throw InputError(w + ": period must be > 0");
      if (l.kind == LoadSpec::Kind::Wiener && !(l.sigma >= 0)) throw InputError(w + ": sigma must be >= 0");
      if (l.kind == LoadSpec::Kind::Mass && !(l.mass >= 0)) throw InputError(w + ": mass must be >= 0");
      if (l.kind == LoadSpec::Kind::Distributed && !(0 <= l.s_begin_fraction && l.s_begin_fraction <= l.s_end_fraction && l.s_end_fraction <= 1))
        throw InputError(w + ": need 0 <= s_begin <= s_end <= 1 (fractions of beta_1)");
    }
  }

  /// The actuation at every sample.
  std::vector<Actuation> path() const {
    std::vector<Eigen::VectorXd> q;
    if (step.size()) {
      const Eigen::VectorXd a = waypoints[0], b = waypoints[1];
      int count = 1;
      for (Eigen::Index j = 0; j < a.size(); ++j)
        if (step(j) != 0.0) count = std::max(count, 1 + static_cast<int>(std::ceil(std::abs(b(j) - a(j)) / std::abs(step(j)) - 1e-9)));
      for (int k = 0; k < count; ++k) {
        Eigen::VectorXd v = a;
        for (Eigen::Index j = 0; j < a.size(); ++j) {
          const double target = a(j) + k * step(j);
          v(j) = step(j) == 0.0 ? a(j) : (step(j) > 0 ? std::min(target, std::max(a(j), b(j))) : std::max(target, std::min(a(j), b(j))));
        }
        q.push_back(v);
      }
    } else {
      const int segs = static_cast<int>(waypoints.size()) - 1;
      for (int k = 0; k < samples; ++k) {
        const double u = double(k) / (samples - 1) * segs;
        const int i = std::min(segs - 1, static_cast<int>(std::floor(u)));
        q.push_back(waypoints[i] + (waypoints[i + 1] - waypoints[i]) * (u - i));
      }
    }
    std::vector<Actuation> out;
    for (const auto& v : q) out.push_back(Actuation::from_q(v));
    return out;
  }
};

/// One simulated sample with its ground truth.
struct SimulatedSample {
  double t = 0.0;
  Actuation q;
  Eigen::Matrix3Xd measured;        ///< (3, NS) with tracker noise
  Eigen::Matrix3Xd true_sensors;    ///< (3, NS) noise-free
  Eigen::Vector3d true_tip = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_force = Eigen::Vector3d::Zero();  ///< resultant of all loads (N)
  Loads loads;
  CosseratResult truth;
  /// Tip displacement from the previous sample (m), and whether it was a snap: the branch the
  /// warm-started solver followed ended, and it landed on another equilibrium (the jump is
  /// over 20 times the previous step and over 2 mm).
  double tip_jump_m = 0.0;
  bool snapped = false;
};

/// Cosserat ground truth along a scenario, sample by sample (warm-started). `truth_robot`
/// gives the physics (e.g. a perturbed copy for model mismatch). `on_sample` sees every
/// sample as soon as it exists (write it, show progress); a failed solve throws
/// ConvergenceError naming the sample after everything before it was delivered.
inline void simulate(const Robot& truth_robot, const Scenario& sc, const std::function<void(const SimulatedSample&)>& on_sample,
                     CosseratOptions options = {}) {
  sc.validate(truth_robot);
  CosseratSolver solver(truth_robot, options);
  const std::vector<Actuation> path = sc.path();
  std::mt19937 noise_rng(sc.noise_seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<std::mt19937> load_rng;
  std::vector<Eigen::Vector3d> wiener(sc.loads.size(), Eigen::Vector3d::Zero());
  for (const auto& l : sc.loads) load_rng.emplace_back(l.seed);
  Eigen::VectorXd guess = Eigen::VectorXd::Zero(solver.unknown_count());
  Eigen::Vector3d previous_tip = Eigen::Vector3d::Zero();
  double previous_jump = 0.0;
  for (std::size_t k = 0; k < path.size(); ++k) {
    SimulatedSample s;
    s.t = k * sc.dt;
    s.q = path[k];
    const double L = s.q.robot_length();
    for (std::size_t j = 0; j < sc.loads.size(); ++j) {
      const LoadSpec& l = sc.loads[j];
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      switch (l.kind) {
        case LoadSpec::Kind::Tip: f = l.force; break;
        case LoadSpec::Kind::Ramp: f = l.force + (l.force_end - l.force) * (path.size() > 1 ? double(k) / (path.size() - 1) : 0.0); break;
        case LoadSpec::Kind::Sinusoid: f = l.force + l.amplitude * std::sin(2 * kPi * s.t / l.period); break;
        case LoadSpec::Kind::Wiener:  // eq. 11: F = F0 + sigma W(t), W a standard Wiener process
          if (k > 0)
            for (int c = 0; c < 3; ++c) wiener[j](c) += l.sigma * std::sqrt(sc.dt) * gauss(load_rng[j]);
          f = l.force + wiener[j];
          break;
        case LoadSpec::Kind::Mass: f = l.mass * l.gravity; break;
        case LoadSpec::Kind::Distributed: {
          const double a = l.s_begin_fraction * L, b = l.s_end_fraction * L;
          s.loads.distributed_forces.push_back({a, b, l.per_length});
          s.true_force += (b - a) * l.per_length;
          continue;
        }
      }
      s.loads.point_forces.push_back({L, f});
      s.true_force += f;
    }
    try {
      s.truth = k == 0 ? solver.solve(s.q, s.loads) : solver.solve(s.q, s.loads, guess);
    } catch (const ConvergenceError& e) {
      throw ConvergenceError("sample " + std::to_string(k + 1) + " (t = " + Robot::num(s.t) + "): " + e.what(), e.residual(),
                             e.iterations());
    }
    guess = s.truth.unknowns;
    s.true_tip = s.truth.tip_position();
    if (k > 0) {
      s.tip_jump_m = (s.true_tip - previous_tip).norm();
      s.snapped = s.tip_jump_m > 2e-3 && s.tip_jump_m > 20.0 * previous_jump;
      previous_jump = s.tip_jump_m;
    }
    previous_tip = s.true_tip;
    const auto ns = static_cast<Eigen::Index>(sc.sensors.size());
    s.true_sensors.resize(3, ns);
    for (Eigen::Index j = 0; j < ns; ++j) {
      const double sj = sc.sensors[j] * L;
      Eigen::Index i = 0;
      while (i + 2 < s.truth.s.size() && s.truth.s(i + 1) < sj) ++i;
      const double w = std::clamp((sj - s.truth.s(i)) / (s.truth.s(i + 1) - s.truth.s(i)), 0.0, 1.0);
      s.true_sensors.col(j) = (1 - w) * s.truth.position.col(i) + w * s.truth.position.col(i + 1);
    }
    s.measured = s.true_sensors;
    if (sc.noise_rms > 0)
      for (Eigen::Index j = 0; j < ns; ++j)
        for (int c = 0; c < 3; ++c) s.measured(c, j) += sc.noise_rms / std::sqrt(3.0) * gauss(noise_rng);
    on_sample(s);
  }
}

}  // namespace ctrforce
