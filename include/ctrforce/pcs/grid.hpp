// ctrforce — the PCS discretisation: the robot's constants, the corners (transition points,
// force and sensor locations) and h equal pieces per section.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/core/config.hpp"
#include "ctrforce/core/robot.hpp"
#include "ctrforce/pcs/types.hpp"

namespace ctrforce::pcs {

/// Immutable PCS definition: robot, force and sensor locations (fractions of beta_1, in
/// (0, 1]), options and per-tube stiffness ratios. `sensor_offsets` (3, NS) or empty: where
/// each tracked point sits relative to the backbone point at its fraction, in the innermost
/// tube's material frame there (TrackerFrame), m.
struct Definition {
  Robot robot;
  std::vector<double> force_fractions, sensor_fractions;
  PcsOptions options;
  Eigen::VectorXd EI, EI_over_GJ;
  Eigen::Matrix3Xd sensor_offsets;

  Definition(Robot r, std::vector<double> forces, std::vector<double> sensors, PcsOptions opt,
             Eigen::Matrix3Xd offsets = {});
  int force_count() const { return static_cast<int>(force_fractions.size()); }
  int sensor_count() const { return static_cast<int>(sensor_fractions.size()); }
  bool has_sensor_offsets() const { return sensor_offsets.cols() != 0; }
};

#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_GRID)
CTRFORCE_INLINE Definition::Definition(Robot r, std::vector<double> forces, std::vector<double> sensors, PcsOptions opt,
                                       Eigen::Matrix3Xd offsets)
    : robot(std::move(r)),
      force_fractions(std::move(forces)),
      sensor_fractions(std::move(sensors)),
      options(opt),
      sensor_offsets(std::move(offsets)) {
  robot.validate();
  options.validate();
  for (const auto* list : {&force_fractions, &sensor_fractions})
    for (double f : *list)
      if (!std::isfinite(f) || f <= 0.0 || f > 1.0)
        throw InputError("PcsModel: location fraction " + Robot::num(f) + " must be in (0, 1]");
  if (sensor_offsets.cols() != 0 && sensor_offsets.cols() != sensor_count())
    throw InputError("PcsModel: " + std::to_string(sensor_offsets.cols()) + " sensor offsets for " +
                     std::to_string(sensor_count()) + " sensors");
  if (!sensor_offsets.allFinite()) throw InputError("PcsModel: non-finite sensor offset");
  if (sensor_offsets.isZero(0.0)) sensor_offsets.resize(3, 0);  // none: the sweeps skip the term
  const int n = robot.tube_count();
  EI.resize(n);
  EI_over_GJ.resize(n);
  for (int i = 0; i < n; ++i) {
    EI(i) = robot.tubes[i].bending_stiffness();
    EI_over_GJ(i) = EI(i) / robot.tubes[i].torsional_stiffness();
  }
}
#endif  // CTRFORCE_DEFINE_PCS_GRID

/// The innermost tube's material frame at a backbone point: the Bishop frame R turned by the
/// tube's twist theta_1 about the tangent (the frame a coil fixed in that tube turns with).
inline Eigen::Matrix3d material_frame(const Eigen::Matrix3d& R_bishop, double theta_1) {
  const double c = std::cos(theta_1), s = std::sin(theta_1);
  Eigen::Matrix3d Rz;
  Rz << c, -s, 0, s, c, 0, 0, 0, 1;
  return R_bishop * Rz;
}

struct Piece {
  double s0 = 0, len = 0;
  int tube_count = 0;
  const Section* section = nullptr;
};

/// The pieces of one actuation. Corner c is the end of piece c - 1 (corner 0 = base).
struct Grid {
  std::vector<Section> sections;
  std::vector<Piece> pieces;
  std::vector<double> force_s, sensor_s;
  std::vector<int> force_corner, sensor_corner;
  std::vector<int> force_order, sensor_order;  ///< indices sorted by corner (sweeps walk them once)

  Grid() = default;
  Grid(const Grid&) = delete;  // pieces point into sections
  Grid& operator=(const Grid&) = delete;
};

CTRFORCE_INLINE void make_grid(const Definition& d, const Actuation& q, int pieces_per_section, Grid& g);
#if !defined(CTRFORCE_COMPILED) || defined(CTRFORCE_DEFINE_PCS_GRID)
CTRFORCE_INLINE void make_grid(const Definition& d, const Actuation& q, int pieces_per_section, Grid& g) {
  const double L = q.robot_length();
  g.force_s.clear();
  g.sensor_s.clear();
  for (double f : d.force_fractions) g.force_s.push_back(f * L);
  for (double f : d.sensor_fractions) g.sensor_s.push_back(f * L);
  std::vector<double> extra = g.force_s;
  extra.insert(extra.end(), g.sensor_s.begin(), g.sensor_s.end());
  g.sections = segment(d.robot, q, extra);
  g.pieces.clear();
  const int h = pieces_per_section;
  for (const Section& sec : g.sections)
    for (int k = 0; k < h; ++k)
      g.pieces.push_back({sec.s_begin + sec.length() * k / h, sec.length() / h, sec.tube_count, &sec});
  // Nearest corner by bisection: the corners are increasing.
  std::vector<double> corner_s(g.pieces.size() + 1, 0.0);
  for (std::size_t j = 0; j < g.pieces.size(); ++j) corner_s[j + 1] = g.pieces[j].s0 + g.pieces[j].len;
  auto corner_of = [&](double s) {
    const auto it = std::lower_bound(corner_s.begin(), corner_s.end(), s);
    std::size_t best = static_cast<std::size_t>(it - corner_s.begin());
    if (best == corner_s.size() || (best > 0 && std::abs(corner_s[best - 1] - s) <= std::abs(corner_s[best] - s)))
      --best;
    return static_cast<int>(best);
  };
  auto locate = [&](const std::vector<double>& where, std::vector<int>& corner, std::vector<int>& order) {
    corner.clear();
    for (double s : where) corner.push_back(corner_of(s));
    order.resize(corner.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return corner[a] < corner[b]; });
  };
  locate(g.force_s, g.force_corner, g.force_order);
  locate(g.sensor_s, g.sensor_corner, g.sensor_order);
}
#endif

}  // namespace ctrforce::pcs
