// The whitened sensor residual (estimator/measurement.hpp): quaternions to coil axes, and the
// prediction Jacobian of positions and coil axes against central differences of the model.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "ctrforce/estimator.hpp"
#include "ctrforce/pcs.hpp"
#include "test_support.hpp"

using namespace ctrforce;
using ctrforce::test::make_q;

TEST(Measurement, QuaternionsGiveTheSensorZAxis) {
  Eigen::Matrix4Xd q(4, 4);
  const double h = std::sqrt(0.5);
  q.col(0) << 1, 0, 0, 0;          // identity: z
  q.col(1) << h, h, 0, 0;          // 90 deg about x: z -> -y
  q.col(2) << 0, 0, 0, 0;          // all zero: out of the field
  q.col(3) << 2 * h, 0, 2 * h, 0;  // 90 deg about y, norm 2: an error
  EXPECT_THROW(axes_from_quaternions(q, "sample 3"), InputError);
  try {
    axes_from_quaternions(q, "sample 3");
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("sample 3: sensor 4: quaternion (qw, qx, qy, qz) has norm 2", 0), 0u)
        << e.what();
  }
  q.col(3) /= 2;
  q(0, 3) *= 1.01;  // rounding in a log: normalised
  const Eigen::Matrix3Xd a = axes_from_quaternions(q, "sample 3");
  EXPECT_LT((a.col(0) - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((a.col(1) + Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_TRUE(a.col(2).hasNaN());
  EXPECT_LT((a.col(3) - Eigen::Vector3d::UnitX()).norm(), 1e-2);
  EXPECT_NEAR(a.col(3).norm(), 1.0, 1e-12);
}

// r(v) of the whitened residual at perturbed inputs v = [F; tau0; alpha] against
// -prediction_jacobian: positions and coil-axis rows, with a measured axis off the model's.
TEST(Measurement, PredictionJacobianMatchesCentralDifferences) {
  PcsOptions o;
  o.fixed_point_tolerance = 1e-13;
  const PcsModel m(ctrforce::test::table2_robot(), {0.5, 1.0}, {0.6, 1.0}, o);
  const Actuation q = make_q({kPi / 4, 0.3, -0.2}, {0.2, 0.12, 0.06});
  Eigen::Matrix3Xd F(3, 2);
  F << 0.01, -0.005, 0.02, 0.01, 0.0, 0.004;
  const Eigen::Vector3d tau0(0.5, -0.3, 0.2);
  const PcsState base = m.evaluate(q, F, tau0);
  SensorReadings y;
  y.positions = (base.sensor_points.array() + 1e-3).matrix();
  y.axes.resize(3, 2);
  y.axes.col(0).setConstant(std::numeric_limits<double>::quiet_NaN());  // a 3-DOF sensor
  y.axes.col(1) = (base.sensor_frames.col(5) + Eigen::Vector3d(0.03, -0.02, 0.0)).normalized();
  const WhitenedResidual r(y, 1e-3, 0.01);
  ASSERT_EQ(r.size(), 6 + 2);
  const pcs::Tangents t = m.tangents(q, F, tau0, base.force_points);
  const Eigen::MatrixXd H = r.prediction_jacobian(t, base);
  const int n = 3, cols = 6 + 2 * n;
  ASSERT_EQ(H.cols(), cols);
  for (int col = 0; col < cols; ++col) {
    const double h = col < 6 ? 1e-5 : 1e-6;
    auto at = [&](double step) {
      Eigen::Matrix3Xd FF = F;
      Eigen::VectorXd tt = tau0;
      Actuation qq = q;
      if (col < 6)
        FF.data()[col] += step;
      else if (col < 6 + n)
        tt(col - 6) += step;
      else
        qq.alpha(col - 6 - n) += step;
      return r.at(m.evaluate(qq, FF, tt));
    };
    const Eigen::VectorXd d = -(at(h) - at(-h)) / (2 * h);
    EXPECT_LT((d - H.col(col)).norm(), 1e-5 * std::max(1.0, d.norm()))
        << "column " << col << "\nfd  " << d.transpose() << "\ngot " << H.col(col).transpose();
  }
}
