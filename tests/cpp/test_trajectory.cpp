// The one estimator driver (estimator/session.hpp, estimator/trajectory.hpp): run_estimator is
// the update loop, recorded as arrays; its session warns about implausible measurements and
// names the source and line of an error, keeping the error's type.
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/io.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using namespace ctrforce::test;

namespace {

const std::vector<double> kSensors{0.5, 1.0};

std::vector<TrackerSample> samples_of(const std::vector<SimSample>& sim) {
  std::vector<TrackerSample> out;
  for (const SimSample& s : sim) {
    TrackerSample t;
    t.t = s.t;
    t.q = s.q;
    t.positions = s.measured;
    t.line = static_cast<long>(out.size()) + 2;  // as in a file: the header is line 1
    out.push_back(t);
  }
  return out;
}

SampleSource source_of(const std::vector<TrackerSample>& rows) {
  auto next = std::make_shared<std::size_t>(0);
  return [&rows, next](TrackerSample& s) {
    if (*next >= rows.size()) return false;
    s = rows[(*next)++];
    return true;
  };
}

const std::vector<SimSample>& truth() {
  static const std::vector<SimSample> sim = simulate(table2_robot(), 30, 0.01, tip_load, kSensors, 0.5e-3, 7);
  return sim;
}

}  // namespace

TEST(RunEstimator, IsTheUpdateLoopRecordedAsArrays) {
  const auto rows = samples_of(truth());
  Estimator a(table2_robot(), {0.5, 1.0}, kSensors), b(table2_robot(), {0.5, 1.0}, kSensors);
  RunOptions o;
  o.shapes_from = 27;
  long sunk = 0;
  const Trajectory tr = run_estimator(a, source_of(rows), o, [&](const RunStep& step) {
    EXPECT_EQ(step.estimate.sample, ++sunk);
    EXPECT_EQ(step.sample.line, sunk + 1);
  });
  ASSERT_EQ(tr.rows(), 30);
  EXPECT_EQ(tr.samples, 30);
  EXPECT_TRUE(tr.error_bars);
  for (long k = 0; k < 30; ++k) {
    const TrackerSample& s = rows[static_cast<std::size_t>(k)];
    const Estimate e = b.update(s.t, s.q, s.positions);
    EXPECT_EQ(tr.t(k), e.t);
    for (int j = 0; j < 2; ++j)
      for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(tr.forces(k, 3 * j + c), e.forces(c, j)) << k;
        EXPECT_EQ(tr.force_std(k, 3 * j + c), e.force_std(j, c)) << k;
        EXPECT_EQ(tr.sensors(k, 3 * j + c), e.sensors(c, j)) << k;
      }
    EXPECT_EQ((tr.resultant_force().row(k).transpose() - (e.forces.col(0) + e.forces.col(1))).norm(), 0.0);
    EXPECT_EQ((tr.resultant_force_std.row(k).transpose() - e.resultant_force_std()).norm(), 0.0);
    EXPECT_EQ((tr.tip.row(k).transpose() - e.tip).norm(), 0.0);
    EXPECT_EQ((tr.position_noise.row(k).transpose() - e.position_noise).norm(), 0.0);
    EXPECT_EQ(tr.residual(k), e.residual);
    EXPECT_EQ(tr.omega_F(k), e.omega_F);
    EXPECT_EQ(tr.status[static_cast<std::size_t>(k)], e.status);
    EXPECT_GT(tr.update_seconds(k), 0.0);
  }
  EXPECT_EQ(tr.shape_rows, (std::vector<long>{27, 28, 29}));
  ASSERT_EQ(tr.shapes.size(), 3u);
  EXPECT_EQ((tr.shapes.back().position - b.shape().position).norm(), 0.0);
  EXPECT_TRUE(tr.warnings.empty());
}

TEST(RunEstimator, StreamsWithoutRecordingAndGoesOnFromTheEstimatorsState) {
  const auto rows = samples_of(truth());
  Estimator est(table2_robot(), {1.0}, kSensors, kpcs());
  RunOptions o;
  o.record = false;
  long sunk = 0;
  const Trajectory tr = run_estimator(est, source_of(rows), o, [&](const RunStep&) { ++sunk; });
  EXPECT_EQ(tr.samples, 30);
  EXPECT_EQ(sunk, 30);
  EXPECT_EQ(tr.rows(), 0);
  EXPECT_FALSE(tr.error_bars);
  EXPECT_EQ(est.samples(), 30);
  // A second run goes on: the first sample of the same log goes back in time.
  try {
    run_estimator(est, source_of(rows), {});
    FAIL() << "accepted a second run back in time";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("<samples>:2: sample 31: time", 0), 0u) << e.what();
  }
}

TEST(EstimatorSession, WarnsWithTheSampleAndLine) {
  auto rows = samples_of(truth());
  rows[9].positions(0, 1) += 2.0;  // sensor 2 at line 11: 2 m off (10 robot lengths), and back
  Estimator est(table2_robot(), {1.0}, kSensors);
  RunOptions o;
  o.source = "log.csv";
  const Trajectory tr = run_estimator(est, source_of(rows), o);
  ASSERT_EQ(tr.warnings.size(), 3u);
  EXPECT_EQ(tr.warnings[0].sample, 10);
  EXPECT_EQ(tr.warnings[0].line, 11);
  EXPECT_EQ(tr.warnings[0].message.rfind("sensor 2 is ", 0), 0u) << tr.warnings[0].message;
  EXPECT_EQ(tr.warnings[1].message.rfind("sensor 2 moved ", 0), 0u) << tr.warnings[1].message;
  EXPECT_EQ(tr.warnings[2].sample, 11);  // moved back
  Estimator quiet(table2_robot(), {1.0}, kSensors);
  o.plausibility = {0.0, 0.0};
  EXPECT_TRUE(run_estimator(quiet, source_of(rows), o).warnings.empty());
}

TEST(EstimatorSession, ErrorsNameTheSourceAndLineAndKeepTheirType) {
  auto rows = samples_of(truth());
  Estimator est(table2_robot(), {1.0}, kSensors);
  EstimatorSession session(est, "log.csv");
  session.step(rows[0]);
  TrackerSample bad = rows[1];
  bad.positions.resize(3, 1);  // one sensor of two
  try {
    session.step(bad);
    FAIL() << "accepted one sensor of two";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "log.csv:3: sample 2: expected 2 sensor positions, got 1");
  }
  bad = rows[1];
  bad.line = 0;  // not from a file: the estimator's sample number is the context
  bad.t = -1.0;
  EXPECT_THROW(
      {
        try {
          session.step(bad);
        } catch (const InputError& e) {
          EXPECT_EQ(std::string(e.what()).rfind("log.csv: sample 2: time -1 goes backwards", 0), 0u) << e.what();
          throw;
        }
      },
      InputError);
  EXPECT_EQ(session.step(rows[1]).sample, 2);  // a rejected sample changes nothing
}

TEST(TrackerLogRows, GivesTheRowsThroughTheTrackerFrame) {
  TrackerLog log;
  log.source = "mm.csv";
  log.t = Eigen::Vector2d(0.0, 0.01);
  log.q.resize(2, 6);
  log.q << 0, 0, 0, 0.1, 0.08, 0.05, 0.1, 0, 0, 0.1, 0.08, 0.05;
  log.positions.resize(2, 3);
  log.positions << 1, 2, 100, std::numeric_limits<double>::quiet_NaN(), 2, 100;
  log.orientations.resize(2, 0);
  log.loads.resize(2, 0);
  log.extra.resize(2, 0);
  log.lines = {2, 5};
  TrackerFrame mm;
  mm.units = "mm";
  mm.metres_per_unit = 1e-3;
  TrackerLogRows rows(log, &mm);
  TrackerSample s;
  ASSERT_TRUE(rows(s));
  EXPECT_EQ(s.line, 2);
  EXPECT_NEAR((s.positions.col(0) - Eigen::Vector3d(1e-3, 2e-3, 0.1)).norm(), 0.0, 1e-15);
  EXPECT_EQ(s.orientations.cols(), 0);
  ASSERT_TRUE(rows(s));
  EXPECT_EQ(s.line, 5);
  EXPECT_DOUBLE_EQ(s.q.alpha(0), 0.1);
  EXPECT_TRUE(std::isnan(s.positions(0, 0)));  // a dropout stays one
  EXPECT_FALSE(rows(s));
  log.t(1) = -1.0;
  EXPECT_THROW(TrackerLogRows bad(log), InputError);  // validated first
}
