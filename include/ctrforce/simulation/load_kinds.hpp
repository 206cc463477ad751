// ctrforce — the load kinds of a scenario. Each kind is one small type with its TOML keys
// (read through a LoadKeys reader that rejects keys the kind does not take), its validation
// and its evaluation per sample; LoadSpec is the variant of all kinds. Adding a kind is one
// struct here plus its name in LoadSpec.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <tuple>
#include <type_traits>
#include <variant>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/errors.hpp"
#include "ctrforce/core/loads.hpp"
#include "ctrforce/core/robot.hpp"

namespace ctrforce {

/// What a load sees at one sample.
struct LoadSample {
  double t = 0.0;           ///< s
  long index = 0;           ///< 0-based sample index
  long count = 1;           ///< samples in the path
  double dt = 0.01;         ///< s
  double robot_length = 0;  ///< beta_1, m
};

/// Per-load state carried along a simulation (random streams).
struct LoadState {
  std::mt19937 rng;
  std::normal_distribution<double> gauss{0.0, 1.0};
  Eigen::Vector3d walk = Eigen::Vector3d::Zero();
};

/// Reads one [[load]] table: typed getters with defaults; every key read is recorded so that
/// the caller can reject the rest. Implemented by the file-format layer (io/scenario_toml.hpp).
class LoadKeys {
 public:
  virtual ~LoadKeys() = default;
  virtual Eigen::Vector3d vec3(const char* key, const Eigen::Vector3d& fallback) = 0;
  virtual double number(const char* key, double fallback) = 0;
  virtual unsigned seed(const char* key, unsigned fallback) = 0;
};

/// The writing side of LoadKeys: each kind's write() names its keys as its read() does (the
/// scenario file's round trip, format_scenario_toml).
class LoadWriter {
 public:
  virtual ~LoadWriter() = default;
  virtual void vec3(const char* key, const Eigen::Vector3d& value) = 0;
  virtual void number(const char* key, double value) = 0;
  virtual void seed(const char* key, unsigned value) = 0;
};

/// A constant tip force (N, base frame).
struct TipLoad {
  static constexpr const char* name = "tip";
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  static TipLoad read(LoadKeys& k) { return {k.vec3("force", Eigen::Vector3d::Zero())}; }
  void write(LoadWriter& w) const { w.vec3("force", force); }
  void validate(const std::string&) const {}
  Eigen::Vector3d tip_force(const LoadSample&, LoadState&) const { return force; }
};

/// A tip force ramped linearly from `force` to `force_end` over the path (N).
struct RampLoad {
  static constexpr const char* name = "ramp";
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), force_end = Eigen::Vector3d::Zero();
  static RampLoad read(LoadKeys& k) {
    return {k.vec3("force", Eigen::Vector3d::Zero()), k.vec3("force_end", Eigen::Vector3d::Zero())};
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.vec3("force_end", force_end);
  }
  void validate(const std::string&) const {}
  Eigen::Vector3d tip_force(const LoadSample& s, LoadState&) const {
    const double u = s.count > 1 ? double(s.index) / double(s.count - 1) : 0.0;
    return force + (force_end - force) * u;
  }
};

/// A tip force oscillating about `force` with `amplitude` (N) and `period` (s).
struct SinusoidLoad {
  static constexpr const char* name = "sinusoid";
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), amplitude = Eigen::Vector3d::Zero();
  double period = 1.0;
  static SinusoidLoad read(LoadKeys& k) {
    return {k.vec3("force", Eigen::Vector3d::Zero()), k.vec3("amplitude", Eigen::Vector3d::Zero()),
            k.number("period", 1.0)};
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.vec3("amplitude", amplitude);
    w.number("period", period);
  }
  void validate(const std::string& where) const {
    if (!(period > 0)) throw InputError(where + ": period must be > 0");
  }
  Eigen::Vector3d tip_force(const LoadSample& s, LoadState&) const {
    return force + amplitude * std::sin(2 * kPi * s.t / period);
  }
};

/// Paper eq. 11: F = F0 + sigma W(t), W a standard 3-D Wiener process (sigma in N/sqrt(s)).
struct WienerLoad {
  static constexpr const char* name = "wiener";
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double sigma = 0.0;
  unsigned seed = 1;
  static WienerLoad read(LoadKeys& k) {
    return {k.vec3("force", Eigen::Vector3d::Zero()), k.number("sigma", 0.0), k.seed("seed", 1)};
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.number("sigma", sigma);
    w.seed("seed", seed);
  }
  void validate(const std::string& where) const {
    if (!(sigma >= 0)) throw InputError(where + ": sigma must be >= 0");
  }
  Eigen::Vector3d tip_force(const LoadSample& s, LoadState& st) const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE Eigen::Vector3d WienerLoad::tip_force(const LoadSample& s, LoadState& st) const {
  if (s.index > 0)
    for (int c = 0; c < 3; ++c) st.walk(c) += sigma * std::sqrt(s.dt) * st.gauss(st.rng);
  return force + st.walk;
}
#endif  // CTRFORCE_DEFINE_SCENARIO_LOADS

/// A hung mass at the tip: its weight mass * gravity (kg, m/s^2; paper: weight along -x).
struct MassLoad {
  static constexpr const char* name = "mass";
  double mass = 0.0;
  Eigen::Vector3d gravity = Eigen::Vector3d(-9.81, 0, 0);
  static MassLoad read(LoadKeys& k) { return {k.number("mass", 0.0), k.vec3("gravity", Eigen::Vector3d(-9.81, 0, 0))}; }
  void write(LoadWriter& w) const {
    w.number("mass", mass);
    w.vec3("gravity", gravity);
  }
  void validate(const std::string& where) const {
    if (!(mass >= 0)) throw InputError(where + ": mass must be >= 0");
  }
  Eigen::Vector3d tip_force(const LoadSample&, LoadState&) const { return mass * gravity; }
};

/// Contact onset and release: `force` (N) on during [t_on, t_off) (s), zero outside.
struct ContactLoad {
  static constexpr const char* name = "contact";
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double t_on = 0.0, t_off = 1e300;
  static ContactLoad read(LoadKeys& k) {
    return {k.vec3("force", Eigen::Vector3d::Zero()), k.number("t_on", 0.0), k.number("t_off", 1e300)};
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.number("t_on", t_on);
    w.number("t_off", t_off);
  }
  void validate(const std::string& where) const {
    if (!(t_on >= 0 && t_off > t_on)) throw InputError(where + ": need 0 <= t_on < t_off (s)");
  }
  Eigen::Vector3d tip_force(const LoadSample& s, LoadState&) const {
    return s.t >= t_on && s.t < t_off ? force : Eigen::Vector3d::Zero();
  }
};

/// A contact force (N, base frame) at a point of the backbone: on over [t_on, t_off) (s), at
/// arc length `at` (fraction of beta_1) and sliding linearly to `to` over that time (to = at,
/// the default: it stays put; sliding needs a finite t_off).
struct PointContactLoad {
  static constexpr const char* name = "point_contact";
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double at = 0.5, to = 0.5, t_on = 0.0, t_off = 1e300;
  static PointContactLoad read(LoadKeys& k) {
    PointContactLoad l;
    l.force = k.vec3("force", Eigen::Vector3d::Zero());
    l.at = k.number("at", 0.5);
    l.to = k.number("to", l.at);
    l.t_on = k.number("t_on", 0.0);
    l.t_off = k.number("t_off", 1e300);
    return l;
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.number("at", at);
    w.number("to", to);
    w.number("t_on", t_on);
    w.number("t_off", t_off);
  }
  void validate(const std::string& where) const {
    if (!(at > 0 && at <= 1 && to > 0 && to <= 1))
      throw InputError(where + ": need at and to in (0, 1] (fractions of beta_1)");
    if (!(t_on >= 0 && t_off > t_on)) throw InputError(where + ": need 0 <= t_on < t_off (s)");
    if (to != at && !(t_off < 1e299)) throw InputError(where + ": a sliding contact (to != at) needs t_off");
  }
  /// Where the contact is at sample `s` (m from the base) and its force there (zero when off).
  PointForce point(const LoadSample& s) const {
    const double u = to == at ? 0.0 : std::clamp((s.t - t_on) / (t_off - t_on), 0.0, 1.0);
    const bool on = s.t >= t_on && s.t < t_off;
    return {(at + u * (to - at)) * s.robot_length, on ? force : Eigen::Vector3d::Zero()};
  }
};

/// A tip force turning about `axis` at `rate` (rad/s) from `force`, its magnitude scaled by
/// 1 + ramp_amplitude * triangle(t / ramp_period) (a +-ramp_amplitude magnitude ramp).
struct TurningLoad {
  static constexpr const char* name = "turning";
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::UnitZ();
  double rate = 0.0, ramp_amplitude = 0.0, ramp_period = 1.0;
  static TurningLoad read(LoadKeys& k) {
    return {k.vec3("force", Eigen::Vector3d::Zero()), k.vec3("axis", Eigen::Vector3d::UnitZ()), k.number("rate", 0.0),
            k.number("ramp_amplitude", 0.0), k.number("ramp_period", 1.0)};
  }
  void write(LoadWriter& w) const {
    w.vec3("force", force);
    w.vec3("axis", axis);
    w.number("rate", rate);
    w.number("ramp_amplitude", ramp_amplitude);
    w.number("ramp_period", ramp_period);
  }
  void validate(const std::string& where) const;
  Eigen::Vector3d tip_force(const LoadSample& s, LoadState&) const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE void TurningLoad::validate(const std::string& where) const {
  if (!(axis.norm() > 0)) throw InputError(where + ": axis must be non-zero");
  if (!(ramp_period > 0)) throw InputError(where + ": ramp_period must be > 0");
  if (!(std::abs(ramp_amplitude) < 1)) throw InputError(where + ": need |ramp_amplitude| < 1");
}

CTRFORCE_INLINE Eigen::Vector3d TurningLoad::tip_force(const LoadSample& s, LoadState&) const {
  const double phase = s.t / ramp_period - std::floor(s.t / ramp_period);  // triangle wave in [-1, 1]
  const double tri = phase < 0.5 ? 4 * phase - 1 : 3 - 4 * phase;
  return (1 + ramp_amplitude * tri) * (Eigen::AngleAxisd(rate * s.t, axis.normalized()) * force);
}
#endif  // CTRFORCE_DEFINE_SCENARIO_LOADS

/// A uniform force per length (N/m) on [s_begin, s_end] given as fractions of beta_1.
struct DistributedLoad {
  static constexpr const char* name = "distributed";
  Eigen::Vector3d per_length = Eigen::Vector3d::Zero();
  double s_begin = 0.0, s_end = 1.0;
  static DistributedLoad read(LoadKeys& k) {
    return {k.vec3("per_length", Eigen::Vector3d::Zero()), k.number("s_begin", 0.0), k.number("s_end", 1.0)};
  }
  void write(LoadWriter& w) const {
    w.vec3("per_length", per_length);
    w.number("s_begin", s_begin);
    w.number("s_end", s_end);
  }
  void validate(const std::string& where) const {
    if (!(0 <= s_begin && s_begin <= s_end && s_end <= 1))
      throw InputError(where + ": need 0 <= s_begin <= s_end <= 1 (fractions of beta_1)");
  }
  DistributedForce distributed(const LoadSample& s) const {
    return {s_begin * s.robot_length, s_end * s.robot_length, per_length};
  }
};

/// A contact patch sliding along the backbone: a uniform force per length (N/m) over a window
/// of `width` (fraction of beta_1) whose centre moves linearly from `from` to `to` (fractions)
/// over the path; the window is clipped to the robot.
struct MovingDistributedLoad {
  static constexpr const char* name = "moving_distributed";
  Eigen::Vector3d per_length = Eigen::Vector3d::Zero();
  double width = 0.2, from = 0.2, to = 0.9;
  static MovingDistributedLoad read(LoadKeys& k) {
    return {k.vec3("per_length", Eigen::Vector3d::Zero()), k.number("width", 0.2), k.number("from", 0.2),
            k.number("to", 0.9)};
  }
  void write(LoadWriter& w) const {
    w.vec3("per_length", per_length);
    w.number("width", width);
    w.number("from", from);
    w.number("to", to);
  }
  void validate(const std::string& where) const;
  DistributedForce distributed(const LoadSample& s) const;
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE void MovingDistributedLoad::validate(const std::string& where) const {
  if (!(width > 0 && width <= 1)) throw InputError(where + ": need 0 < width <= 1 (fraction of beta_1)");
  if (!(0 <= from && from <= 1 && 0 <= to && to <= 1))
    throw InputError(where + ": need from and to in [0, 1] (fractions of beta_1)");
}

CTRFORCE_INLINE DistributedForce MovingDistributedLoad::distributed(const LoadSample& s) const {
  const double u = s.count > 1 ? static_cast<double>(s.index) / static_cast<double>(s.count - 1) : 0.0;
  const double c = from + u * (to - from);
  const double a = std::clamp(c - width / 2, 0.0, 1.0), b = std::clamp(c + width / 2, 0.0, 1.0);
  return {a * s.robot_length, b * s.robot_length, per_length};
}
#endif  // CTRFORCE_DEFINE_SCENARIO_LOADS

/// Every load kind, once: the registration list.
using LoadKinds = std::tuple<TipLoad, WienerLoad, SinusoidLoad, RampLoad, ContactLoad, TurningLoad, DistributedLoad,
                             MovingDistributedLoad, MassLoad, PointContactLoad>;

namespace detail {
template <typename Tuple>
struct VariantOf;
template <typename... Kinds>
struct VariantOf<std::tuple<Kinds...>> {
  using type = std::variant<Kinds...>;
};
}  // namespace detail

using LoadSpec = detail::VariantOf<LoadKinds>::type;

/// The names of all load kinds, for messages ("tip, wiener, ...").
CTRFORCE_INLINE std::string load_kind_names();
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE std::string load_kind_names() {
  std::string out;
  auto add = [&](const char* n) { out += (out.empty() ? "" : ", ") + std::string(n); };
  std::apply([&](auto... kinds) { (add(decltype(kinds)::name), ...); }, LoadKinds{});
  return out;
}
#endif

/// Read a load of the kind called `kind`; InputError if there is none.
CTRFORCE_INLINE LoadSpec read_load(const std::string& kind, LoadKeys& keys, const std::string& where);

/// The kind's name of `load`, its keys written to `w`.
inline std::string write_load(const LoadSpec& load, LoadWriter& w) {
  return std::visit(
      [&w](const auto& l) {
        l.write(w);
        return std::string(std::decay_t<decltype(l)>::name);
      },
      load);
}
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE LoadSpec read_load(const std::string& kind, LoadKeys& keys, const std::string& where) {
  std::optional<LoadSpec> out;
  auto try_kind = [&](auto tag) {
    using K = decltype(tag);
    if (!out && kind == K::name) out = K::read(keys);
  };
  std::apply([&](auto... kinds) { (try_kind(kinds), ...); }, LoadKinds{});
  if (!out) throw InputError(where + ": unknown type '" + kind + "' (" + load_kind_names() + ")");
  std::visit([&](const auto& l) { l.validate(where); }, *out);
  return *out;
}
#endif

/// Add this load at one sample to `loads`; returns its resultant (N).
CTRFORCE_INLINE Eigen::Vector3d apply_load(const LoadSpec& spec, const LoadSample& s, LoadState& state, Loads& loads);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE Eigen::Vector3d apply_load(const LoadSpec& spec, const LoadSample& s, LoadState& state, Loads& loads) {
  return std::visit(
      [&](const auto& l) -> Eigen::Vector3d {
        using K = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<K, DistributedLoad> || std::is_same_v<K, MovingDistributedLoad>) {
          const DistributedForce d = l.distributed(s);
          loads.distributed_forces.push_back(d);
          return (d.s_end - d.s_begin) * d.force_per_length_world;
        } else if constexpr (std::is_same_v<K, PointContactLoad>) {
          const PointForce p = l.point(s);
          loads.point_forces.push_back(p);
          return p.force_world;
        } else {
          const Eigen::Vector3d f = l.tip_force(s, state);
          loads.point_forces.push_back({s.robot_length, f});
          return f;
        }
      },
      spec);
}
#endif

/// The seed of a load's random stream (only Wiener loads draw from it).
CTRFORCE_INLINE unsigned load_seed(const LoadSpec& spec);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_SCENARIO_LOADS)
CTRFORCE_INLINE unsigned load_seed(const LoadSpec& spec) {
  if (const auto* w = std::get_if<WienerLoad>(&spec)) return w->seed;
  return 1;
}
#endif

}  // namespace ctrforce
