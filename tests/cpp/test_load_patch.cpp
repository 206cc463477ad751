// A line load as one uniform patch at an unknown place (`--forces patch`,
// estimator/load_patch.hpp): the patch's columns against differences of the model with its
// points moved, and round trips against Cosserat on the Table 2 robot with three sensors at
// k/3 (issue 27's setting): a uniform load on [0.35, 0.75] of the length, and a patch sliding
// along the robot.
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

namespace {

struct PatchRun {
  std::vector<double> resultant_error, centroid_error, covered_centroid, covered_resultant, tip_error, extent;
};

// The last half of the iekf at its defaults with `--forces patch` on a uniform load of
// resultant R (N) on [s0(u), s1(u)] (fractions of beta_1, u from 0 to 1 over the run).
PatchRun run_patch(const Eigen::Vector3d& R, double c0, double c1, double width, double noise, int samples) {
  const auto window = [&](double u) {
    return std::make_pair(c0 + (c1 - c0) * u - width / 2, c0 + (c1 - c0) * u + width / 2);
  };
  const auto loads = [&](const Actuation& q, double t) {
    Loads l;
    const double L = q.robot_length(), u = t / (0.01 * (samples - 1));
    const auto [a, b] = window(u);
    l.distributed_forces.push_back({a * L, b * L, R / ((b - a) * L)});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), samples, 0.01, loads, kThirds, noise, 11);
  Estimator est = Estimator::patch_load(table2_robot(), kThirds);
  PatchRun r;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    if (i < sim.size() / 2) continue;
    const double L = sim[i].q.robot_length(), u = sim[i].t / (0.01 * (samples - 1));
    const auto [a, b] = window(u);
    const double c = 0.5 * (a + b) * L;
    EXPECT_EQ(e.line.node_s.size(), 2);
    r.resultant_error.push_back((e.line.resultant - R).norm() / R.norm());
    r.centroid_error.push_back(std::abs(e.line.centroid - c));
    r.covered_centroid.push_back(std::abs(e.line.centroid - c) <= e.line.centroid_std ? 1.0 : 0.0);
    const Eigen::Vector3d err = e.line.resultant - R;
    double inside = 0;
    for (int k = 0; k < 3; ++k) inside += std::abs(err(k)) <= e.line.resultant_std(k) ? 1.0 / 3 : 0.0;
    r.covered_resultant.push_back(inside);
    r.tip_error.push_back((e.tip - sim[i].truth.tip_position()).norm() / L);
    r.extent.push_back(e.line.node_s(1) - e.line.node_s(0));
  }
  return r;
}

}  // namespace

TEST(LoadPatch, ColumnsMatchDifferencesOfTheMovedPoints) {
  const Robot robot = table2_robot();
  const Actuation q = paper_path(0.5);
  const double L = q.robot_length(), c = 0.55 * L, e = 0.3 * L;
  const Eigen::Vector3d F(0.0, 0.05, 0.01);
  const PcsModel base(robot, LoadPatch::fractions(c, e, L, 0.05), kThirds);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.tube_count());
  const PcsState st = base.solve(q, LoadPatch::point_forces(F), tau0);
  const int n = robot.tube_count();
  const pcs::Tangents t = base.tangents(q, LoadPatch::point_forces(F), tau0, st.force_points, false, true);
  const Eigen::MatrixXd S = LoadPatch::state_columns(t.sensors, 2 * n);
  ASSERT_EQ(S.cols(), 5 + 2 * n);
  auto sensors_at = [&](const Eigen::Vector3d& f, double cc, double ee) {
    const PcsState s = base.with_force_fractions(LoadPatch::fractions(cc, ee, L, 0.05))
                           .evaluate(q, LoadPatch::point_forces(f), tau0, &st.force_points, false, nullptr, 1e-14);
    return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(s.sensor_points.data(), 9));
  };
  const double h = 1e-5, hf = 1e-4;
  const Eigen::VectorXd fd_c = (sensors_at(F, c + h, e) - sensors_at(F, c - h, e)) / (2 * h);
  const Eigen::VectorXd fd_e = (sensors_at(F, c, e + h) - sensors_at(F, c, e - h)) / (2 * h);
  const Eigen::VectorXd fd_f =
      (sensors_at(F + Eigen::Vector3d(0, hf, 0), c, e) - sensors_at(F - Eigen::Vector3d(0, hf, 0), c, e)) / (2 * hf);
  // the location columns are the discrete model's to its order (test_pcs_tangent.cpp: 4e-5 at 5 pieces)
  EXPECT_LT((S.col(3 + 2 * n) - fd_c).norm(), 1e-3 * fd_c.norm()) << fd_c.transpose();
  EXPECT_LT((S.col(4 + 2 * n) - fd_e).norm(), 2e-2 * fd_e.norm() + 1e-6) << fd_e.transpose();
  EXPECT_LT((S.col(1) - fd_f).norm(), 1e-6 * (1 + fd_f.norm()));
}

TEST(LoadPatch, ResultantCentroidAndExtentOfAStretch) {
  // Issue 27's setting: 60 mN on [0.35, 0.75] of the length, three sensors, 0.5 mm.
  const auto t0 = std::chrono::steady_clock::now();
  const PatchRun r = run_patch(Eigen::Vector3d(0.0, 0.06, 0.0), 0.55, 0.55, 0.4, 0.5e-3, 300);
  std::printf(
      "stretch: resultant %.1f %% (coverage %.2f), centroid %.2f mm (coverage %.2f), extent %.1f mm, tip %.3f %% (%.1f "
      "s)\n",
      100 * median(r.resultant_error), mean(r.covered_resultant), 1e3 * median(r.centroid_error),
      mean(r.covered_centroid), 1e3 * median(r.extent), 100 * median(r.tip_error),
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  const PatchRun m = run_patch(Eigen::Vector3d(0.0, 0.06, 0.0), 0.3, 0.8, 0.3, 0.5e-3, 400);
  std::printf("sliding: resultant %.1f %% (coverage %.2f), centroid %.2f mm (coverage %.2f), extent %.1f mm\n",
              100 * median(m.resultant_error), mean(m.covered_resultant), 1e3 * median(m.centroid_error),
              mean(m.covered_centroid), 1e3 * median(m.extent));
  EXPECT_LT(median(r.resultant_error), 0.10);
  EXPECT_LT(median(r.centroid_error), 10e-3);
  EXPECT_LT(median(r.tip_error), 0.003);
}

TEST(LoadPatch, AContactThatComesOnAndSlides) {
  // Before the contact there is no load to place: the centroid and extent keep their prior,
  // held at the widest by scaling their rows and columns (clipping the diagonal alone made the
  // covariance of the correlated pair indefinite at the onset, and every later sample failed).
  const auto loads = [](const Actuation& q, double t) {
    Loads l;
    if (t >= 0.5) l.point_forces.push_back({(0.4 + 0.1 * (t - 0.5)) * q.robot_length(), Eigen::Vector3d(0, 0.06, 0)});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), 300, 0.01, loads, kThirds, 0.5e-3, 11);
  Estimator est = Estimator::patch_load(table2_robot(), kThirds);
  int held = 0;
  std::vector<double> tip, force;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    held += e.status == SampleStatus::NoEquilibrium;
    if (i < 100) continue;
    tip.push_back((e.tip - sim[i].truth.tip_position()).norm() / sim[i].q.robot_length());
    force.push_back((e.line.resultant - Eigen::Vector3d(0, 0.06, 0)).norm() / 0.06);
  }
  std::printf("onset: %d samples held, tip %.3f %%, resultant %.1f %%\n", held, 100 * median(tip), 100 * median(force));
  EXPECT_EQ(held, 0);
  EXPECT_LT(median(tip), 0.003);
  EXPECT_LT(median(force), 0.15);
}
