// The project-compiled N_Vector arithmetic against SUNDIALS' own serial kernels.
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "ctrforce/cosserat/nvector.hpp"

using namespace ctrforce::detail;

namespace {

constexpr int kSize = 37;

class SundialsVector : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(SUNContext_Create(nullptr, &ctx_), 0);
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    for (int k = 0; k < 4; ++k) {
      ours_[k] = nvec::make(kSize, ctx_);
      stock_[k] = N_VNew_Serial(kSize, ctx_);
      for (int i = 0; i < kSize; ++i) NV_Ith_S(ours_[k], i) = NV_Ith_S(stock_[k], i) = u(rng);
    }
    NV_Ith_S(ours_[3], 4) = NV_Ith_S(stock_[3], 4) = 0.0;  // a zero for the inverse test
    for (int i = 0; i < kSize; ++i)
      NV_Ith_S(ours_[2], i) = NV_Ith_S(stock_[2], i) = std::abs(NV_Ith_S(stock_[2], i)) + 0.1;
  }
  void TearDown() override {
    for (int k = 0; k < 4; ++k) {
      N_VDestroy(ours_[k]);
      N_VDestroy(stock_[k]);
    }
    SUNContext_Free(&ctx_);
  }
  static void expect_equal(N_Vector a, N_Vector b, const char* what) {
    for (int i = 0; i < kSize; ++i) EXPECT_NEAR(NV_Ith_S(a, i), NV_Ith_S(b, i), 1e-14) << what << " entry " << i;
  }
  SUNContext ctx_ = nullptr;
  N_Vector ours_[4] = {}, stock_[4] = {};
};

}  // namespace

TEST_F(SundialsVector, ElementwiseOpsMatchStockSerial) {
  N_Vector* o = ours_;
  N_Vector* s = stock_;
  N_VLinearSum(0.3, o[0], -1.7, o[1], o[3]);
  N_VLinearSum(0.3, s[0], -1.7, s[1], s[3]);
  expect_equal(o[3], s[3], "linear sum");
  N_VProd(o[0], o[1], o[3]), N_VProd(s[0], s[1], s[3]);
  expect_equal(o[3], s[3], "prod");
  N_VDiv(o[0], o[2], o[3]), N_VDiv(s[0], s[2], s[3]);
  expect_equal(o[3], s[3], "div");
  N_VScale(-2.5, o[0], o[3]), N_VScale(-2.5, s[0], s[3]);
  expect_equal(o[3], s[3], "scale");
  N_VAbs(o[0], o[3]), N_VAbs(s[0], s[3]);
  expect_equal(o[3], s[3], "abs");
  N_VInv(o[2], o[3]), N_VInv(s[2], s[3]);
  expect_equal(o[3], s[3], "inv");
  N_VAddConst(o[0], 0.7, o[3]), N_VAddConst(s[0], 0.7, s[3]);
  expect_equal(o[3], s[3], "add const");
  N_VCompare(0.5, o[0], o[3]), N_VCompare(0.5, s[0], s[3]);
  expect_equal(o[3], s[3], "compare");
  N_VConst(1.25, o[3]), N_VConst(1.25, s[3]);
  expect_equal(o[3], s[3], "const");
}

TEST_F(SundialsVector, ReductionsMatchStockSerial) {
  N_Vector* o = ours_;
  N_Vector* s = stock_;
  EXPECT_NEAR(N_VDotProd(o[0], o[1]), N_VDotProd(s[0], s[1]), 1e-13);
  EXPECT_DOUBLE_EQ(N_VMaxNorm(o[0]), N_VMaxNorm(s[0]));
  EXPECT_NEAR(N_VWrmsNorm(o[0], o[2]), N_VWrmsNorm(s[0], s[2]), 1e-14);
  EXPECT_NEAR(N_VWrmsNormMask(o[0], o[2], o[1]), N_VWrmsNormMask(s[0], s[2], s[1]), 1e-14);
  EXPECT_DOUBLE_EQ(N_VMin(o[0]), N_VMin(s[0]));
  EXPECT_NEAR(N_VWL2Norm(o[0], o[2]), N_VWL2Norm(s[0], s[2]), 1e-13);
  EXPECT_NEAR(N_VL1Norm(o[0]), N_VL1Norm(s[0]), 1e-13);
  EXPECT_NEAR(N_VMinQuotient(o[0], o[3]), N_VMinQuotient(s[0], s[3]), 1e-14);
  EXPECT_NEAR(N_VWSqrSumLocal(o[0], o[2]), N_VWSqrSumLocal(s[0], s[2]), 1e-13);
  EXPECT_EQ(N_VInvTest(o[3], o[1]), N_VInvTest(s[3], s[1]));  // o[3] holds a zero: false
  EXPECT_EQ(N_VInvTest(o[2], o[1]), SUNTRUE);
}

TEST_F(SundialsVector, FusedOpsAllowAliasing) {
  double c[3] = {0.5, -1.5, 2.0};
  // Reference by hand, then every aliasing pattern SUNDIALS may use.
  std::vector<double> expect(kSize);
  for (int i = 0; i < kSize; ++i)
    expect[i] = c[0] * NV_Ith_S(stock_[0], i) + c[1] * NV_Ith_S(stock_[1], i) + c[2] * NV_Ith_S(stock_[2], i);
  for (int target : {3, 0, 1, 2}) {
    N_Vector v[4];
    for (int k = 0; k < 4; ++k) v[k] = N_VClone(ours_[k]), N_VScale(1.0, stock_[k], v[k]);
    N_Vector X[3] = {v[0], v[1], v[2]};
    ASSERT_EQ(N_VLinearCombination(3, c, X, v[target]), 0);
    for (int i = 0; i < kSize; ++i) EXPECT_NEAR(NV_Ith_S(v[target], i), expect[i], 1e-13) << "z = X[" << target << "]";
    for (N_Vector w : v) N_VDestroy(w);
  }
  double a[2] = {0.25, -3.0};
  N_Vector Y[2] = {ours_[1], ours_[2]}, Z[2] = {ours_[3], ours_[2]};
  N_Vector Ys[2] = {stock_[1], stock_[2]}, Zs[2] = {stock_[3], stock_[2]};
  ASSERT_EQ(N_VScaleAddMulti(2, a, ours_[0], Y, Z), 0);
  ASSERT_EQ(N_VScaleAddMulti(2, a, stock_[0], Ys, Zs), 0);
  expect_equal(ours_[3], stock_[3], "scale add multi, Z[0]");
  expect_equal(ours_[2], stock_[2], "scale add multi, Z[1] = Y[1]");
}

TEST_F(SundialsVector, ClonesKeepTheProjectKernels) {
  N_Vector c = N_VClone(ours_[0]);
  EXPECT_EQ(c->ops->nvlinearcombination, &nvec::linear_combination);
  EXPECT_EQ(c->ops->nvwrmsnorm, &nvec::wrms_norm);
  N_VDestroy(c);
}
