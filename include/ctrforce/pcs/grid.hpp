// ctrforce — the PCS discretisation: the robot's constants, the corners (transition points,
// force and sensor locations) and h equal pieces per section.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "ctrforce/pcs/types.hpp"
#include "ctrforce/robot.hpp"

namespace ctrforce::pcs {

/// Immutable PCS definition: robot, force and sensor locations (fractions of beta_1, in
/// (0, 1]), options and per-tube stiffness ratios.
struct Definition {
  Robot robot;
  std::vector<double> force_fractions, sensor_fractions;
  PcsOptions options;
  Eigen::VectorXd EI, EI_over_GJ;

  Definition(Robot r, std::vector<double> forces, std::vector<double> sensors, PcsOptions opt)
      : robot(std::move(r)), force_fractions(std::move(forces)), sensor_fractions(std::move(sensors)), options(opt) {
    robot.validate();
    options.validate();
    for (const auto* list : {&force_fractions, &sensor_fractions})
      for (double f : *list)
        if (!std::isfinite(f) || f <= 0.0 || f > 1.0)
          throw InputError("PcsModel: location fraction " + Robot::num(f) + " must be in (0, 1]");
    const int n = robot.tube_count();
    EI.resize(n);
    EI_over_GJ.resize(n);
    for (int i = 0; i < n; ++i) {
      EI(i) = robot.tubes[i].bending_stiffness();
      EI_over_GJ(i) = EI(i) / robot.tubes[i].torsional_stiffness();
    }
  }
  int force_count() const { return static_cast<int>(force_fractions.size()); }
  int sensor_count() const { return static_cast<int>(sensor_fractions.size()); }
};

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

  Grid() = default;
  Grid(const Grid&) = delete;  // pieces point into sections
  Grid& operator=(const Grid&) = delete;
};

inline void make_grid(const Definition& d, const Actuation& q, int pieces_per_section, Grid& g) {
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
  auto corner_of = [&](double s) {
    int best = 0;
    double dist = std::abs(s);
    for (std::size_t j = 0; j < g.pieces.size(); ++j) {
      const double c = g.pieces[j].s0 + g.pieces[j].len;
      if (std::abs(c - s) < dist) {
        dist = std::abs(c - s);
        best = static_cast<int>(j) + 1;
      }
    }
    return best;
  };
  g.force_corner.clear();
  g.sensor_corner.clear();
  for (double s : g.force_s) g.force_corner.push_back(corner_of(s));
  for (double s : g.sensor_s) g.sensor_corner.push_back(corner_of(s));
}

}  // namespace ctrforce::pcs
