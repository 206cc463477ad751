// Contacts at unknown points (ObserverOptions::locate_forces, `--forces free`): the iekf
// estimates each force's arc length with the force. Round trips against Cosserat on the Table 2
// robot with three sensors at k/3 (issue 27's setting), noise-free and at 0.5 mm; the tip as
// the limit case; a contact that comes on; one tip sensor, which cannot locate a contact.
#include <algorithm>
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

const Eigen::Vector3d kContact(0.0, 0.06, 0.0);  // N

ObserverOptions located() {
  ObserverOptions o;
  o.locate_forces = true;
  return o;
}

struct ContactRun {
  std::vector<double> location_error, location_std, force_error, tip_error, covered;
};

// The last half of a run of the iekf with one located force against the truth: a contact of
// kContact at `fraction` of beta_1 from t_on on.
ContactRun run_contact(double fraction, const std::vector<double>& sensors, double noise, int samples,
                       double t_on = 0.0, std::vector<Estimate>* all = nullptr, bool told = false,
                       double model_uncertainty = 0.05) {
  const auto loads = [&](const Actuation& q, double t) {
    Loads l;
    if (t >= t_on - 1e-12) l.point_forces.push_back({fraction * q.robot_length(), kContact});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), samples, 0.01, loads, sensors, noise, 11);
  ObserverOptions o = located();
  o.locate_forces = !told;
  o.model_uncertainty = model_uncertainty;
  Estimator est(table2_robot(), {told ? fraction : 1.0}, sensors, o);
  ContactRun r;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    if (all) all->push_back(e);
    if (i < sim.size() / 2) continue;
    const double s_true = fraction * sim[i].q.robot_length();
    r.force_error.push_back((e.forces.col(0) - kContact).norm() / kContact.norm());
    if (told) continue;
    EXPECT_EQ(e.locations.size(), 1);
    EXPECT_EQ(e.location_std.size(), 1);
    r.location_error.push_back(std::abs(e.locations(0) - s_true));
    r.location_std.push_back(e.location_std(0));
    r.covered.push_back(std::abs(e.locations(0) - s_true) <= e.location_std(0) ? 1.0 : 0.0);
    r.tip_error.push_back((e.tip - sim[i].truth.tip_position()).norm() / sim[i].q.robot_length());
  }
  return r;
}

}  // namespace

TEST(LocatedForces, FindAContactAtMidLengthNoiseFree) {
  const ContactRun r = run_contact(0.55, kThirds, 0.0, 120);
  EXPECT_LT(median(r.location_error), 1e-3);
  EXPECT_LT(median(r.force_error), 0.03);
  EXPECT_LT(median(r.tip_error), 1e-3);
}

TEST(LocatedForces, FindAContactAtMidLengthThroughHalfAMillimetreOfNoise) {
  // Issue 27's setting: 60 mN at 0.55 of the length, three sensors, 0.5 mm. The force is as
  // good as an estimator told the true location gets on the same log; the band of s holds the
  // truth in 45-95 % of the samples for an exact model, and more at the defaults, which allow
  // for a robot model 5 % off (model_uncertainty).
  const ContactRun r = run_contact(0.55, kThirds, 0.5e-3, 300);
  const ContactRun told = run_contact(0.55, kThirds, 0.5e-3, 300, 0.0, nullptr, true);
  const ContactRun exact = run_contact(0.55, kThirds, 0.5e-3, 300, 0.0, nullptr, false, 0.0);
  std::printf(
      "location error %.2f mm (1-sigma %.2f mm, exact-model bars %.2f mm), force error %.1f %% (told the location "
      "%.1f %%), tip %.3f %% of beta_1, coverage %.2f (exact-model bars %.2f)\n",
      1e3 * median(r.location_error), 1e3 * median(r.location_std), 1e3 * median(exact.location_std),
      100 * mean(r.force_error), 100 * mean(told.force_error), 100 * median(r.tip_error), mean(r.covered),
      mean(exact.covered));
  EXPECT_LT(median(r.location_error), 5e-3);
  EXPECT_LT(mean(r.force_error), 1.3 * mean(told.force_error));
  EXPECT_LT(median(r.tip_error), 0.003);
  EXPECT_GE(mean(exact.covered), 0.45);
  EXPECT_LE(mean(exact.covered), 0.95);
  EXPECT_GE(mean(r.covered), mean(exact.covered));
}

TEST(LocatedForces, TheTipIsTheLimitCase) {
  const ContactRun r = run_contact(1.0, kThirds, 0.0, 80);
  EXPECT_LT(median(r.location_error), 1e-3);
  EXPECT_LT(median(r.force_error), 0.03);
}

TEST(LocatedForces, AContactThatComesOnIsLocatedOnlyThen) {
  std::vector<Estimate> all;
  const ContactRun r = run_contact(0.5, kThirds, 0.0, 160, 0.5, &all);
  // Before the contact there is no force to locate: the location keeps its wide prior.
  for (int i = 20; i < 50; ++i) EXPECT_GT(all[i].location_std(0), 0.03) << "sample " << i;
  EXPECT_LT(median(r.location_error), 1.5e-3);
  EXPECT_LT(median(r.force_error), 0.05);
  EXPECT_LT(r.location_std.back(), 5e-3);
}

TEST(LocatedForces, OneTipSensorCannotLocateAContact) {
  // A force anywhere and a larger one nearer the base bend a tip the same way: the data leave
  // the location unknown, and the band says so (LocationEvidence: it reaches both ends of the
  // robot) instead of the place the force prior prefers (small forces: near the tip).
  const ContactRun r = run_contact(0.55, {1.0}, 0.5e-3, 120);
  std::printf("one tip sensor: location error %.1f mm, 1-sigma %.1f mm, coverage %.2f\n",
              1e3 * median(r.location_error), 1e3 * median(r.location_std), mean(r.covered));
  const double L = paper_path(1.0).robot_length();
  EXPECT_GT(median(r.location_std), 0.3 * L);
  EXPECT_GE(mean(r.covered), 0.95);  // the band reaches both ends of the robot: it holds the truth
  const ContactRun three = run_contact(0.55, kThirds, 0.5e-3, 120);
  EXPECT_LT(median(three.location_std), 0.05 * L);  // three sensors do locate it
}

TEST(LocatedForces, TwoFreeContactsForOneFindItAndLeaveTheOtherUnlocated) {
  // free:2 on a single contact: the resultant and the contact's place come back; the second
  // contact carries no force, so its location stays unknown, as wide as the prior and no
  // wider (its model-error allowance would otherwise grow without bound).
  const auto loads = [](const Actuation& q, double) {
    Loads l;
    l.point_forces.push_back({0.55 * q.robot_length(), kContact});
    return l;
  };
  const std::vector<SimSample> sim = simulate(table2_robot(), 120, 0.01, loads, kThirds, 0.0, 5);
  Estimator est(table2_robot(), {0.5, 1.0}, kThirds, located());
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const Estimate e = est.update(sim[i].t, sim[i].q, sim[i].measured);
    if (i < 60) continue;
    const double L = sim[i].q.robot_length(), widest = ObserverOptions::kMaxLocationStd * L;
    // The second contact keeps a few mN (the pair is nearly an equivalent force set): 7 mN at most.
    EXPECT_LT((e.forces.col(0) + e.forces.col(1) - kContact).norm(), 0.15 * kContact.norm()) << "sample " << i;
    const int located_one = e.forces.col(0).norm() > e.forces.col(1).norm() ? 0 : 1;
    EXPECT_LT(std::abs(e.locations(located_one) - 0.55 * L), 2e-3) << "sample " << i;
    EXPECT_LE(e.location_std(1 - located_one), L) << "sample " << i;  // bounded: the model-error allowance capped
    EXPECT_GT(e.location_std(1 - located_one), 0.5 * widest) << "sample " << i;
  }
}

TEST(LocatedForces, TheEstimatesCsvHasTheLocationColumns) {
  std::ostringstream os;
  write_estimates_header(os, 2, true, 3, true);
  EXPECT_NE(os.str().find("s_1,ss_1,s_2,ss_2,tip_x"), std::string::npos) << os.str();
  std::ostringstream fixed;
  write_estimates_header(fixed, 2, true, 3);
  EXPECT_EQ(fixed.str().find("ss_1"), std::string::npos);
}

TEST(LocatedForces, NeedTheIekfWithoutRateStates) {
  ObserverOptions o = located();
  o.method = EstimatorMethod::Kpcs;
  EXPECT_THROW(Estimator(table2_robot(), {1.0}, kThirds, o), InputError);
  o = located();
  o.force_rate_noise = 0.1;
  EXPECT_THROW(Estimator(table2_robot(), {1.0}, kThirds, o), InputError);
}

TEST(LocatedForces, ParseFreeAndFreeK) {
  const ForceLocationSpec one = parse_force_locations("free", "--forces");
  EXPECT_TRUE(one.located);
  EXPECT_EQ(one.fractions, std::vector<double>{1.0});
  const ForceLocationSpec two = parse_force_locations("free:2", "--forces");
  EXPECT_EQ(two.fractions, (std::vector<double>{0.5, 1.0}));
  EXPECT_FALSE(parse_force_locations("3", "--forces").located);
  for (const char* bad : {"free:", "free:0", "free:x", "freeze"})
    EXPECT_THROW(parse_force_locations(bad, "--forces"), InputError) << bad;
}
