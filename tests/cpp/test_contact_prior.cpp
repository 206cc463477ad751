// The iekf's contact prior for located loads (estimator/contact_prior.hpp): its weight (along
// the tangent, scaled by the normal force and the prior's spread, faded where the sensors see
// and at the tip), the PCS tangents at the force points, and a round trip against Cosserat on
// the Table 2 robot with three sensors at k/3 and 0.5 mm noise (issue 27's setting): a small
// load sliding along the body, whose force along the backbone the sensors barely see.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

TEST(ContactPrior, WeightIsAlongTheTangentAndScaledByTheNormalForce) {
  const Eigen::Vector3d t = Eigen::Vector3d(1, 2, 2).normalized();
  const Eigen::Vector3d n = t.unitOrthogonal();
  const Eigen::Matrix3d P = 1e-6 * Eigen::Matrix3d::Identity(), unseen = Eigen::Matrix3d::Zero();
  const double mu = 0.3;
  // Nothing seen: |F_n|^2 / (mu^2 (E|F_n|^2)^2); the force's part along t does not enter.
  const Eigen::Vector3d F = 0.02 * n + 0.05 * t;
  const double known = 0.02 * 0.02, total = known + 2e-6;
  const double expected = known / (mu * mu * total * total);
  EXPECT_NEAR(ContactPrior::weight(mu, t, 0.5, F, P, unseen), expected, 1e-9 * expected);
  EXPECT_NEAR(ContactPrior::weight(mu, t, 0.5, 0.02 * n, P, unseen), expected, 1e-9 * expected);
  // Twice the coefficient, a quarter of the weight; off at 0.
  EXPECT_NEAR(ContactPrior::weight(2 * mu, t, 0.5, F, P, unseen), expected / 4, 1e-9 * expected);
  EXPECT_EQ(ContactPrior::weight(0.0, t, 0.5, F, P, unseen), 0.0);
  // The tip's contact pushes along the axis too: none at the tip, half way into the zone half.
  EXPECT_EQ(ContactPrior::weight(mu, t, 1.0, F, P, unseen), 0.0);
  EXPECT_NEAR(ContactPrior::weight(mu, t, 1.0 - ContactPrior::kTipZone / 2, F, P, unseen), expected / 2,
              1e-9 * expected);
  // No contact told from zero: no bound; at most 1 / (4 mu^2 tr P_n) whatever the force.
  EXPECT_NEAR(ContactPrior::weight(mu, t, 0.5, 0.05 * t, P, unseen), 0.0, 1e-12 * expected);
  EXPECT_LT(ContactPrior::weight(mu, t, 0.5, 1e-6 * n, P, unseen), 1e-3 * expected);
  for (double f : {1e-4, 1e-3, 3e-3, 0.01, 0.1})
    EXPECT_LE(ContactPrior::weight(mu, t, 0.5, f * n, P, unseen), 1.0 / (4 * mu * mu * 2e-6) * (1 + 1e-12)) << f;
  // Seen along t: faded as the force prior fades; seen across t only: untouched.
  const double s2 = mu * mu * total;
  const Eigen::Matrix3d along = (100 * ForcePrior::kSeenScale / s2) * t * t.transpose();
  EXPECT_LT(ContactPrior::weight(mu, t, 0.5, F, P, along), 1e-7 * expected);
  const Eigen::Matrix3d across = (100 * ForcePrior::kSeenScale / s2) * n * n.transpose();
  EXPECT_NEAR(ContactPrior::weight(mu, t, 0.5, F, P, across), expected, 1e-9 * expected);
  // add_to: rank one along each load's tangent, in that load's block only.
  Eigen::MatrixXd ridge = Eigen::MatrixXd::Zero(8, 8);  // two located forces: [F1; F2; s1; s2]
  Eigen::Matrix3Xd tangents(3, 2);
  tangents << t, n;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(8);
  x.segment<3>(0) = F;
  ContactPrior::add_to(ridge, mu, tangents, {0.5, 1.0}, x, Eigen::MatrixXd::Identity(8, 8) * 1e-6,
                       Eigen::MatrixXd::Zero(8, 8));
  EXPECT_NEAR((ridge.block<3, 3>(0, 0) - expected * t * t.transpose()).norm(), 0.0, 1e-9 * expected);
  const double rest = ridge.bottomRightCorner(5, 5).norm();  // the second at the tip; no location rows
  EXPECT_EQ(rest, 0.0);
}

TEST(ContactPrior, ForceTangentsAreTheBackbones) {
  const Robot robot = table2_robot();
  const Actuation q = paper_path(0.5);
  const double L = q.robot_length(), h = 1e-4;
  const Eigen::Vector3d F(0.0, 0.03, 0.01);
  Eigen::VectorXd tau0 = Eigen::VectorXd::Zero(robot.tube_count());
  for (double at : {0.2, 0.55, 0.9}) {
    const PcsModel model(robot, {at}, kThirds);
    const PcsState st = model.solve(q, F, tau0);
    ASSERT_EQ(st.force_tangents.cols(), 1);
    EXPECT_NEAR(st.force_tangents.col(0).norm(), 1.0, 1e-12);
    // the unloaded backbone moved along: its points' difference at the force's place
    auto point = [&](double f) {
      const PcsModel m(robot, {f}, kThirds);
      Eigen::VectorXd t0 = Eigen::VectorXd::Zero(robot.tube_count());
      return Eigen::Vector3d(m.solve(q, Eigen::Vector3d::Zero(), t0).force_points.col(0));
    };
    const PcsState unloaded = model.solve(q, Eigen::Vector3d::Zero(), tau0);
    const Eigen::Vector3d fd = (point(at + h / L) - point(at - h / L)).normalized();
    // PCS corners: the tangent is the piece's (5 pieces per section), the difference a chord
    EXPECT_GT(unloaded.force_tangents.col(0).dot(fd), 1.0 - 1e-3) << at;
  }
}

namespace {

// The resultant error (mean over samples 20..) of the iekf with `--forces patch` or `free` on
// the tracking benchmark's sliding load: 0.14 N/m over 0.3 of the length, its centre moving
// from 0.25 to 0.85 of it over 4 s.
double sliding_load_error(bool patch, double friction) {
  const int samples = 400;
  const auto loads = [&](const Actuation& q, double t) {
    Loads l;
    const double L = q.robot_length(), c = 0.25 + 0.6 * t / (0.01 * (samples - 1));
    l.distributed_forces.push_back({(c - 0.15) * L, (c + 0.15) * L, Eigen::Vector3d(0, 0.14, 0)});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), samples, 0.01, loads, kThirds, 0.5e-3, 11);
  ObserverOptions opt;
  opt.contact_friction = friction;
  if (!patch) opt.locate_forces = true;
  Estimator est = patch ? Estimator::patch_load(table2_robot(), kThirds, opt)
                        : Estimator(table2_robot(), std::vector<double>{1.0}, kThirds, opt);
  double err = 0, rms = 0;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    if (i < 20) continue;
    const Eigen::Vector3d R = 0.14 * 0.3 * sim[i].q.robot_length() * Eigen::Vector3d::UnitY();
    const Eigen::Vector3d got = patch ? Eigen::Vector3d(e.line.resultant) : Eigen::Vector3d(e.forces.col(0));
    err += (got - R).norm();
    rms += R.squaredNorm();
  }
  const double n = static_cast<double>(sim.size() - 20);
  return (err / n) / std::sqrt(rms / n);
}

}  // namespace

TEST(ContactPrior, ASmallLoadSlidingAlongTheBodyKeepsItsResultant) {
  // 8 mN moves the sensors by about the noise; along the backbone they see it hardly at all,
  // and without the prior the estimate there wandered by more than the load.
  const double patch = sliding_load_error(true, 0.3), patch_off = sliding_load_error(true, 0.0);
  const double free = sliding_load_error(false, 0.3), free_off = sliding_load_error(false, 0.0);
  std::printf("sliding 8 mN: patch %.1f %% (without the prior %.1f %%), one contact %.1f %% (%.1f %%)\n", 100 * patch,
              100 * patch_off, 100 * free, 100 * free_off);
  EXPECT_LT(patch, 0.6 * patch_off);
  EXPECT_LT(patch, 0.30);
  EXPECT_LT(free, free_off);
}
