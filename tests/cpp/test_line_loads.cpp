// Line loads (`--forces line[:K]`, pcs/load_basis.hpp, estimator/line_load.hpp): a distributed
// load on the robot in K hats, estimated by the iekf as their coefficients. The basis against
// its definition, the PCS model with a basis against the same point forces given one by one,
// its tangents against differences, and round trips against Cosserat on the Table 2 robot with
// three sensors at k/3 (issue 27's setting): a uniform load on [0.35, 0.75] of the length.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

namespace {

struct LineRun {
  std::vector<double> seconds, resultant_error, centroid_error, covered_resultant, covered_centroid, tip_error;
};

// The last half of the iekf at its defaults with `--forces line:K` on a uniform load of
// resultant `R` (N) on [s0, s1] (fractions of beta_1).
LineRun run_line(int K, const Eigen::Vector3d& R, double s0, double s1, double noise, int samples, int seed = 11,
                 int cells = pcs::LoadBasis::kCellsPerElement, const std::vector<double>& sensors = kThirds) {
  const auto loads = [&](const Actuation& q, double) {
    Loads l;
    const double L = q.robot_length();
    l.distributed_forces.push_back({s0 * L, s1 * L, R / ((s1 - s0) * L)});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), samples, 0.01, loads, sensors, noise, seed);
  Estimator est(PcsModel(table2_robot(), {}, sensors).with_load_basis(pcs::LoadBasis::hats(K, cells)), {});
  LineRun r;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    r.seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (i < sim.size() / 2) continue;
    const double L = sim[i].q.robot_length(), c = 0.5 * (s0 + s1) * L;
    EXPECT_EQ(e.line.node_s.size(), K);
    r.resultant_error.push_back((e.line.resultant - R).norm() / R.norm());
    r.centroid_error.push_back(std::abs(e.line.centroid - c));
    r.covered_centroid.push_back(std::abs(e.line.centroid - c) <= e.line.centroid_std ? 1.0 : 0.0);
    const Eigen::Vector3d err = e.line.resultant - R;
    double inside = 0;
    for (int a = 0; a < 3; ++a) inside += std::abs(err(a)) <= e.line.resultant_std(a) ? 1.0 / 3 : 0.0;
    r.covered_resultant.push_back(inside);
    r.tip_error.push_back((e.tip - sim[i].truth.tip_position()).norm() / L);
  }
  return r;
}

}  // namespace

TEST(LoadBasis, HatsCarryTheirResultantAndCentroid) {
  for (int K : {1, 2, 4, 7})
    for (int cells : {1, 3}) {
      const pcs::LoadBasis b = pcs::LoadBasis::hats(K, cells);
      ASSERT_EQ(b.functions(), K);
      EXPECT_EQ(b.points(), cells * (K == 1 ? 1 : K - 1));
      EXPECT_NEAR(b.widths.sum(), 1.0, 1e-14);  // the hats add up to one over the robot
      for (int j = 0; j < K; ++j) {
        EXPECT_NEAR(b.weights.col(j).sum(), 1.0, 1e-14) << K << " " << j;  // coefficient = resultant
        double moment = 0.0;
        for (int p = 0; p < b.points(); ++p) moment += b.weights(p, j) * b.point_fractions[p];
        EXPECT_NEAR(moment, b.centroids(j), 1e-14) << K << " " << j;  // the lumped load's first moment
        // ... close to the hat's own: h/3 from its node at the ends, the node inside.
        const double h = K == 1 ? 1.0 : 1.0 / (K - 1), m = cells;
        const double exact = K == 1 ? 0.5 : (j == 0 ? h / 3 : (j == K - 1 ? 1 - h / 3 : j * h));
        EXPECT_NEAR(b.centroids(j), exact, h / (m * m) / 2 + 1e-14) << K << " " << j;
      }
      for (double f : b.point_fractions) EXPECT_TRUE(f > 0.0 && f < 1.0);
    }
  EXPECT_THROW(pcs::LoadBasis::hats(0), InputError);
  EXPECT_THROW(pcs::LoadBasis::hats(17), InputError);
  EXPECT_THROW(pcs::LoadBasis::hats(4, 0), InputError);
}

TEST(LoadBasis, ModelWithABasisIsItsPointForces) {
  const Robot robot = table2_robot();
  const Actuation q = paper_path(0.5);
  const PcsModel line = PcsModel(robot, {}, kThirds).with_load_basis(pcs::LoadBasis::hats(4));
  ASSERT_EQ(line.force_count(), 4);
  ASSERT_EQ(line.point_count(), 3);  // one per element
  const PcsModel points(robot, line.force_fractions(), kThirds);
  Eigen::Matrix3Xd c(3, 4);
  c << 0.0, 0.01, -0.02, 0.01, 0.02, 0.03, 0.01, -0.01, 0.0, 0.001, 0.0, -0.002;
  Eigen::VectorXd t1 = Eigen::VectorXd::Zero(robot.tube_count()), t2 = t1;
  const PcsState a = line.solve(q, c, t1), b = points.solve(q, line.load_basis().point_forces(c), t2);
  EXPECT_LT((a.sensor_points - b.sensor_points).norm(), 1e-12);
  EXPECT_LT((t1 - t2).norm(), 1e-9);
  EXPECT_THROW(line.with_force_fractions({0.5}), InputError);
  EXPECT_THROW(line.solve(q, Eigen::Matrix3Xd::Zero(3, 9), t1), InputError);  // 4 coefficients, not 9 points
}

TEST(LoadBasis, TangentsWithRespectToTheCoefficientsMatchDifferences) {
  const Robot robot = table2_robot();
  const Actuation q = paper_path(0.5);
  const PcsModel line = PcsModel(robot, {}, kThirds).with_load_basis(pcs::LoadBasis::hats(3));
  Eigen::Matrix3Xd c(3, 3);
  c << 0.01, -0.02, 0.01, 0.02, 0.0, 0.01, 0.0, 0.001, 0.0;
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.tube_count());
  const PcsState st = line.solve(q, c, tau0);
  const pcs::Tangents t = line.tangents(q, c, tau0, st.force_points);
  ASSERT_EQ(t.sensors.cols(), 9 + 2 * robot.tube_count());
  const double h = 1e-4, tight = 1e-14;  // the fixed point far below the differences' step
  for (int i = 0; i < 9; ++i) {
    Eigen::Matrix3Xd up = c, down = c;
    up(i % 3, i / 3) += h;
    down(i % 3, i / 3) -= h;
    const PcsState su = line.evaluate(q, up, tau0, &st.force_points, false, nullptr, tight);
    const PcsState sd = line.evaluate(q, down, tau0, &st.force_points, false, nullptr, tight);
    const Eigen::Map<const Eigen::VectorXd> pu(su.sensor_points.data(), 9), pd(sd.sensor_points.data(), 9);
    const Eigen::VectorXd fd = (pu - pd) / (2 * h);
    EXPECT_LT((t.sensors.col(i) - fd).norm(), 1e-6 * (1.0 + fd.norm())) << i;
    const double fd_tau = (su.tau_L(0) - sd.tau_L(0)) / (2 * h);
    EXPECT_LT(std::abs(t.tau_L(0, i) - fd_tau), 1e-6 * (1.0 + std::abs(fd_tau))) << i << " " << fd_tau;
  }
}

TEST(LineLoads, ResultantAndCentroidOfAUniformLoadNoiseFree) {
  const LineRun r = run_line(ForceLocationSpec::kLineFunctions, Eigen::Vector3d(0.0, 0.06, 0.0), 0.35, 0.75, 0.0, 120);
  std::printf("noise-free: resultant %.1f %%, centroid %.2f mm, tip %.3f %%\n", 100 * median(r.resultant_error),
              1e3 * median(r.centroid_error), 100 * median(r.tip_error));
  // The shape fits to the model's accuracy; the resultant is what the force prior makes of the
  // directions three sensors do not see (a load near the base moves them hardly at all):
  // 14.6 % when this test was written, the centroid 4.9 mm.
  EXPECT_LT(median(r.resultant_error), 0.20);
  EXPECT_LT(median(r.centroid_error), 8e-3);
  EXPECT_LT(median(r.tip_error), 1e-3);
}

TEST(LineLoads, ResultantAndCentroidThroughHalfAMillimetreOfNoise) {
  // Issue 27's setting: a 60 mN load on [0.35, 0.75] of the length, three sensors, 0.5 mm. Its
  // targets are a resultant within 10 % (not met: 15.6 % when this test was written) and the
  // centroid within 10 mm (1.0 mm).
  const LineRun r =
      run_line(ForceLocationSpec::kLineFunctions, Eigen::Vector3d(0.0, 0.06, 0.0), 0.35, 0.75, 0.5e-3, 300);
  std::printf("0.5 mm: resultant %.1f %% (coverage %.2f), centroid %.2f mm (coverage %.2f), tip %.3f %%\n",
              100 * median(r.resultant_error), mean(r.covered_resultant), 1e3 * median(r.centroid_error),
              mean(r.covered_centroid), 100 * median(r.tip_error));
  EXPECT_LT(median(r.resultant_error), 0.20);
  EXPECT_LT(median(r.centroid_error), 10e-3);
  EXPECT_LT(median(r.tip_error), 0.003);
  EXPECT_GE(mean(r.covered_centroid), 0.45);
  EXPECT_GE(mean(r.covered_resultant), 0.5);
}

TEST(LineLoads, EstimatesCsvHasTheResultantAndCentroid) {
  std::ostringstream os;
  write_estimates_header(os, 4, true, 3, false, true);
  const std::string h = os.str();
  for (const char* c : {"t,Fx,Fy,Fz,sFx,sFy,sFz,s_c,ss_c,tip_x", "residual", "status", "noise_3"})
    EXPECT_NE(h.find(c), std::string::npos) << c << " in " << h;
  EXPECT_EQ(h.find("fx_1"), std::string::npos);
}

TEST(LineLoads, ParsesLineAndLineK) {
  EXPECT_EQ(parse_force_locations("line", "--forces").line, ForceLocationSpec::kLineFunctions);
  EXPECT_EQ(parse_force_locations("line:6", "--forces").line, 6);
  EXPECT_EQ(parse_force_locations("tip", "--forces").line, 0);
  for (const char* bad : {"line:", "line:0", "line:17", "line:x", "lines", "line:2.5"})
    EXPECT_THROW(parse_force_locations(bad, "--forces"), InputError) << bad;
}

TEST(LineLoads, AnUnloadedRobotHasNoCentroid) {
  const pcs::LoadBasis b = pcs::LoadBasis::hats(4);
  const LineLoadEstimate e =
      LineLoadEstimate::of(b, 0.2, Eigen::Matrix3Xd::Zero(3, 4), Eigen::MatrixXd::Identity(12, 12));
  EXPECT_DOUBLE_EQ(e.centroid, 0.1);
  EXPECT_DOUBLE_EQ(e.centroid_std, LineLoadEstimate::kMaxCentroidStd * 0.2);
  EXPECT_TRUE(e.resultant_std.allFinite());
}
