// The analytic PCS tangents (pcs/tangent.hpp) against central differences of the full model
// (fixed point solved at every perturbed point), loaded and unloaded, both piece schemes.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "ctrforce/pcs.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;

namespace {

struct Case {
  std::string name;
  std::vector<double> forces, sensors;
  bool midpoint;
  double load;          // N, scale of the forces
  double offset = 0.0;  // m, scale of the sensor offsets (tracked points off the backbone)
};

// The case's forces: load-scaled, a different direction each.
Eigen::Matrix3Xd loads_of(const Case& c, int nf) {
  Eigen::Matrix3Xd F(3, nf);
  for (int k = 0; k < nf; ++k)
    F.col(k) = c.load * Eigen::Vector3d(std::cos(1.3 * k), std::sin(0.7 * k + 1), 0.3 * k - 0.4);
  return F;
}

// Stacked outputs [tau_L; sensors; force points; tip rotation vector against R_ref].
Eigen::VectorXd outputs(const PcsModel& m, const Actuation& q, const Eigen::Matrix3Xd& F, const Eigen::VectorXd& tau0,
                        const Eigen::Matrix3d& R_ref) {
  const PcsState s = m.evaluate(q, F, tau0, nullptr, true);
  const int n = m.robot().tube_count(), ns = m.sensor_count(), nf = m.force_count();
  Eigen::VectorXd y(n + 3 * ns + 3 * nf + 3);
  const Eigen::AngleAxisd aa(s.rotation.back() * R_ref.transpose());
  y << s.tau_L, Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 3 * ns),
      Eigen::Map<const Eigen::VectorXd>(s.force_points.data(), 3 * nf), aa.angle() * aa.axis();
  return y;
}

}  // namespace

class PcsTangents : public ::testing::TestWithParam<Case> {};

TEST_P(PcsTangents, MatchCentralDifferencesOfTheFullModel) {
  const Case& c = GetParam();
  PcsOptions o;
  o.midpoint = c.midpoint;
  o.fixed_point_tolerance = 1e-12;
  Eigen::Matrix3Xd offsets(3, c.offset != 0.0 ? static_cast<Eigen::Index>(c.sensors.size()) : 0);
  for (Eigen::Index k = 0; k < offsets.cols(); ++k)
    offsets.col(k) = c.offset * Eigen::Vector3d(0.4 + 0.3 * k, -0.7, 1.0 - 0.5 * k);
  PcsModel m(ctrforce::test::table2_robot(), c.forces, c.sensors, o, offsets);
  const int n = 3, nf = m.force_count(), ns = m.sensor_count();
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  const Eigen::Matrix3Xd F = loads_of(c, nf);
  const Eigen::Vector3d tau0(0.5, -0.3, 0.2);
  const PcsState base = m.evaluate(q, F, tau0, nullptr, true);
  ASSERT_TRUE(base.converged);
  const pcs::Tangents t = m.tangents(q, F, tau0, base.force_points, true);
  // The chord (I - d xi/dP)^{-1} against the central differences of the explicit sweep.
  const Eigen::MatrixXd chord_fd = m.jacobians(q, F, tau0).fixed_point_inverse;
  ASSERT_EQ(t.fixed_point_inverse.rows(), 3 * nf);
  EXPECT_LT((t.fixed_point_inverse - chord_fd).norm(), 1e-5 * std::max(1.0, chord_fd.norm()))
      << c.name << "\n"
      << t.fixed_point_inverse << "\n---\n"
      << chord_fd;
  const int cols = 3 * nf + 2 * n;
  ASSERT_EQ(t.sensors.cols(), cols);
  const Eigen::Matrix3d R_tip = base.rotation.back();
  for (int col = 0; col < cols; ++col) {
    const double h = col < 3 * nf ? 1e-5 : 1e-6;
    auto at = [&](double step) {
      Eigen::Matrix3Xd FF = F;
      Eigen::VectorXd tt = tau0;
      Actuation qq = q;
      if (col < 3 * nf)
        FF.data()[col] += step;
      else if (col < 3 * nf + n)
        tt(col - 3 * nf) += step;
      else
        qq.alpha(col - 3 * nf - n) += step;
      return outputs(m, qq, FF, tt, R_tip);
    };
    const Eigen::VectorXd d = (at(h) - at(-h)) / (2 * h);
    auto expect_close = [&](const Eigen::VectorXd& ref, const Eigen::VectorXd& got, double floor, const char* what) {
      EXPECT_LT((ref - got).norm(), 1e-5 * std::max(floor, ref.norm()))
          << c.name << " " << what << " column " << col << "\nref " << ref.transpose() << "\ngot " << got.transpose();
    };
    expect_close(d.head(n), t.tau_L.col(col), 1.0, "tau_L");
    expect_close(d.segment(n, 3 * ns), t.sensors.col(col), 1e-3, "sensors");
    expect_close(d.segment(n + 3 * ns, 3 * nf), t.force_points.col(col), 1e-3, "force points");
    if (c.sensors.back() == 1.0) expect_close(d.tail(3), t.sensor_rotations.col(col).tail(3), 1e-2, "tip rotation");
  }
}

INSTANTIATE_TEST_SUITE_P(
    Loads, PcsTangents,
    ::testing::Values(Case{"unloaded_one_force", {1.0}, {1.0}, true, 0.0},
                      Case{"tip_force_midpoint", {1.0}, {0.5, 1.0}, true, 0.02},
                      Case{"tip_force_paper_scheme", {1.0}, {0.5, 1.0}, false, 0.02},
                      Case{"three_forces_three_sensors", {0.3, 0.7, 1.0}, {0.35, 0.7, 1.0}, true, 0.01},
                      Case{"heavy_two_forces", {0.5, 1.0}, {0.6, 1.0}, true, 0.05},
                      Case{"no_sensor_at_the_tip", {0.4, 0.9}, {0.25, 0.8}, true, 0.02},
                      Case{"sensor_offsets", {0.5, 1.0}, {0.6, 1.0}, true, 0.02, 3e-3},
                      Case{"sensor_offsets_paper_scheme", {1.0}, {0.5, 1.0}, false, 0.02, 5e-3}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

// d/ds_k (the force's arc length): the analytic columns against central differences of the
// model with the force fraction moved (one-sided for a force at the tip). The columns are the
// continuum's derivative; the discrete model's also moves its pieces with s_k, which changes
// its discretisation error: the agreement grows with the pieces, at the scheme's order
// (midpoint: second, x1/16 from 5 to 20 pieces; the paper's corner scheme: first, x1/4).
class PcsLocationTangents : public ::testing::TestWithParam<Case> {};

TEST_P(PcsLocationTangents, MatchDifferencesOfTheModelWithTheForceMoved) {
  const Case& c = GetParam();
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  const double L = q.robot_length();
  double last_error = 0.0;
  for (const int pieces : {5, 20}) {
    PcsOptions o;
    o.midpoint = c.midpoint;
    o.fixed_point_tolerance = 1e-13;
    o.pieces_per_section = pieces;
    const PcsModel m(ctrforce::test::table2_robot(), c.forces, c.sensors, o);
    const int n = 3, nf = m.force_count(), ns = m.sensor_count();
    const Eigen::Matrix3Xd F = loads_of(c, nf);
    const Eigen::Vector3d tau0(0.5, -0.3, 0.2);
    const PcsState base = m.evaluate(q, F, tau0, nullptr, true);
    ASSERT_TRUE(base.converged);
    const pcs::Tangents t = m.tangents(q, F, tau0, base.force_points, false, true);
    ASSERT_EQ(t.sensors.cols(), 4 * nf + 2 * n);
    const pcs::Tangents plain = m.tangents(q, F, tau0, base.force_points);
    EXPECT_EQ(t.sensors.leftCols(3 * nf + 2 * n), plain.sensors) << "the other columns do not change";
    double worst = 0.0;
    for (int k = 0; k < nf; ++k) {
      auto at = [&](double ds) {
        std::vector<double> fr = c.forces;
        fr[k] += ds / L;
        const PcsState s = m.with_force_fractions(fr).evaluate(q, F, tau0, nullptr, false);
        Eigen::VectorXd y(n + 3 * ns + 3 * nf);
        y << s.tau_L, Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 3 * ns),
            Eigen::Map<const Eigen::VectorXd>(s.force_points.data(), 3 * nf);
        return y;
      };
      const double h = 1e-5;
      const bool tip = c.forces[k] == 1.0;
      const Eigen::VectorXd d = tip ? Eigen::VectorXd((3 * at(0.0) - 4 * at(-h) + at(-2 * h)) / (2 * h))
                                    : Eigen::VectorXd((at(h) - at(-h)) / (2 * h));
      const int col = 3 * nf + 2 * n + k;
      Eigen::VectorXd got(n + 3 * ns + 3 * nf);
      got << t.tau_L.col(col), t.sensors.col(col), t.force_points.col(col);
      const double e = (d - got).norm() / std::max(1e-3, d.norm());
      EXPECT_LT(e, c.midpoint ? 2e-2 : 0.2) << c.name << " pieces " << pieces << " force " << k << "\nref "
                                            << d.transpose() << "\ngot " << got.transpose();
      worst = std::max(worst, e);
    }
    if (pieces == 20) {
      EXPECT_LT(worst, std::max(1e-6, (c.midpoint ? 0.15 : 0.35) * last_error)) << c.name << ": not converging";
    }
    last_error = worst;
    std::printf("%s pieces %d: relative error %.2e\n", c.name.c_str(), pieces, worst);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Loads, PcsLocationTangents,
    ::testing::Values(Case{"tip_force", {1.0}, {0.5, 1.0}, true, 0.02},
                      Case{"mid_force_three_sensors", {0.55}, {1.0 / 3, 2.0 / 3, 1.0}, true, 0.06},
                      Case{"two_forces_paper_scheme", {0.4, 0.8}, {1.0 / 3, 2.0 / 3, 1.0}, false, 0.03},
                      Case{"three_forces_heavy", {0.3, 0.62, 0.9}, {0.35, 0.7, 1.0}, true, 0.1}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });
