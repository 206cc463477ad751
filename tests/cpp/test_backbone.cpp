// The sensing model on a sampled backbone (core/backbone.hpp) against a circular arc.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ctrforce/core/backbone.hpp"

using namespace ctrforce;

namespace {
/// A planar arc of curvature k in the x-z plane, bending toward +x, sampled every h: positions,
/// Bishop frames (a rotation about y by k s) and a constant twist.
struct Arc {
  double k = 10.0, h = 0.01, length = 0.1, twist = 0.3;
  Eigen::Vector3d at(double s) const { return {(1 - std::cos(k * s)) / k, 0, std::sin(k * s) / k}; }
  Eigen::Matrix3d frame(double s) const {
    return Eigen::AngleAxisd(k * s, Eigen::Vector3d::UnitY()).toRotationMatrix();
  }
  void sample(Eigen::VectorXd& s, Eigen::Matrix3Xd& p, std::vector<Eigen::Matrix3d>& R, Eigen::VectorXd& th) const {
    const int n = static_cast<int>(std::round(length / h)) + 1;
    s = Eigen::VectorXd::LinSpaced(n, 0, length);
    p.resize(3, n);
    R.clear();
    th = Eigen::VectorXd::Constant(n, twist);
    for (int i = 0; i < n; ++i) {
      p.col(i) = at(s(i));
      R.push_back(frame(s(i)));
    }
  }
};
}  // namespace

TEST(TrackedPoints, FourthOrderOnAnArcWithFramesAndOffsetsInTheMaterialFrame) {
  const Arc arc;
  Eigen::VectorXd s, th;
  Eigen::Matrix3Xd p;
  std::vector<Eigen::Matrix3d> R;
  arc.sample(s, p, R, th);
  const std::vector<double> fractions = {0.05, 0.33, 0.5, 0.77, 1.0};
  const TrackedPoints t = tracked_points(s, p, R, th, arc.length, fractions);
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(arc.twist, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (std::size_t k = 0; k < fractions.size(); ++k) {
    const double x = fractions[k] * arc.length;
    // Hermite with the tangents: h^4 k^3 / 384 = 2.6e-8 m at most; linear would be k h^2 / 8 = 1.25e-4 m.
    EXPECT_LT((t.positions.col(static_cast<Eigen::Index>(k)) - arc.at(x)).norm(), 3e-8) << fractions[k];
    EXPECT_LT((t.frames[k] - arc.frame(x) * twist).norm(), 1e-12) << fractions[k];
  }
  // An offset turns with the material frame: at the tip, 1 mm along its x and 2 mm along its z.
  Eigen::Matrix3Xd offsets = Eigen::Matrix3Xd::Zero(3, 5);
  offsets.col(4) << 1e-3, 0, 2e-3;
  const TrackedPoints off = tracked_points(s, p, R, th, arc.length, fractions, offsets);
  const Eigen::Vector3d want = arc.at(arc.length) + arc.frame(arc.length) * twist * offsets.col(4);
  EXPECT_LT((off.positions.col(4) - want).norm(), 1e-15);
  EXPECT_EQ(off.positions.col(0), t.positions.col(0));
  EXPECT_THROW(tracked_points(s, p, R, th, arc.length, fractions, Eigen::Matrix3Xd::Zero(3, 2)), InputError);
}
