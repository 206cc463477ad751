// The rod equations' linearisation (rod_rhs_with_variations) against central differences of
// rod_rhs itself, in the variation coordinates (frame rotation in its own axes).
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "ctrforce/cosserat/rod.hpp"

using namespace ctrforce::detail;

namespace {

struct RodCase {
  RhsData data;
  SectionData section;
  Eigen::VectorXd y;
};

RodCase random_case(int n, int present, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RodCase c;
  c.data.layout.n = n;
  c.data.EI = Eigen::VectorXd(n);
  c.data.EI_over_GJ = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) {
    c.data.EI(i) = 0.01 * (1.5 + u(rng));
    c.data.EI_over_GJ(i) = 1.3 + 0.1 * u(rng);
  }
  c.section.tube_count = present;
  c.section.kappa = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < present; ++i) c.section.kappa(i) = i == 1 ? 0.0 : 10.0 * (1.2 + u(rng));  // one straight
  c.section.sum_EI = c.data.EI.head(present).sum();
  c.section.n_mid = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.1;
  c.section.w = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3;
  c.section.s_mid = 0.05;
  c.data.section = &c.section;
  const CosseratLayout& L = c.data.layout;
  c.y = Eigen::VectorXd::Zero(L.size());
  for (int k = 0; k < 3; ++k) c.y(L.p + k) = u(rng);
  const Eigen::Matrix3d R = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  Eigen::Map<Eigen::Matrix3d>(c.y.data() + L.R) = R;
  for (int k = 0; k < 3; ++k) c.y(L.m + k) = 0.02 * u(rng);
  for (int i = 0; i < n; ++i) {
    c.y(L.theta + i) = 3.0 * u(rng);
    c.y(L.uz() + i) = 5.0 * u(rng);
  }
  return c;
}

// y moved by h along the variation v: R exp(h [phi]x), m + h dm, theta + h dtheta, uz + h duz.
Eigen::VectorXd moved(const RodCase& c, const Eigen::VectorXd& v, double h) {
  const CosseratLayout& L = c.data.layout;
  const VariationLayout V{L.n};
  Eigen::VectorXd y = c.y;
  const Eigen::Vector3d phi = v.segment<3>(V.phi);
  const Eigen::Matrix3d E = Eigen::AngleAxisd(h * phi.norm(), phi.normalized()).toRotationMatrix();
  Eigen::Map<Eigen::Matrix3d>(y.data() + L.R) = Eigen::Map<const Eigen::Matrix3d>(c.y.data() + L.R) * E;
  y.segment<3>(L.m) += h * v.segment<3>(V.m);
  y.segment(L.theta, L.n) += h * v.segment(V.theta, L.n);
  y.segment(L.uz(), L.n) += h * v.segment(V.uz(), L.n);
  return y;
}

// The derivative of the variation coordinates of y(h) relative to y, at h = 0, by central
// differences of rod_rhs: the rotation part is vee(d/ds (R^T R_h)) / h.
Eigen::VectorXd difference_derivative(const RodCase& c, const Eigen::VectorXd& v, double s) {
  const CosseratLayout& L = c.data.layout;
  const VariationLayout V{L.n};
  const double h = 1e-6;
  Eigen::VectorXd d(V.size());
  Eigen::VectorXd f0(L.size()), fp(L.size()), fm(L.size());
  rod_rhs(c.data, s, c.y.data(), f0.data());
  const Eigen::VectorXd yp = moved(c, v, h), ym = moved(c, v, -h);
  rod_rhs(c.data, s, yp.data(), fp.data());
  rod_rhs(c.data, s, ym.data(), fm.data());
  Eigen::Map<const Eigen::Matrix3d> R(c.y.data() + L.R), dR(f0.data() + L.R);
  auto rate = [&](const Eigen::VectorXd& yh, const Eigen::VectorXd& fh) {  // d/ds (R^T R_h)
    return Eigen::Matrix3d(dR.transpose() * Eigen::Map<const Eigen::Matrix3d>(yh.data() + L.R) +
                           R.transpose() * Eigen::Map<const Eigen::Matrix3d>(fh.data() + L.R));
  };
  const Eigen::Matrix3d dE = (rate(yp, fp) - rate(ym, fm)) / (2 * h);
  d.segment<3>(V.phi) = Eigen::Vector3d(dE(2, 1) - dE(1, 2), dE(0, 2) - dE(2, 0), dE(1, 0) - dE(0, 1)) / 2;
  d.segment<3>(V.m) = (fp - fm).segment<3>(L.m) / (2 * h);
  d.segment(V.theta, L.n) = (fp - fm).segment(L.theta, L.n) / (2 * h);
  d.segment(V.uz(), L.n) = (fp - fm).segment(L.uz(), L.n) / (2 * h);
  EXPECT_LT((dE + dE.transpose()).norm(), 1e-6) << "the rotation rate is not skew";
  return d;
}

}  // namespace

TEST(Rod, VariationsMatchDifferencesOfTheRightHandSide) {
  for (const auto& [n, present] : {std::pair{1, 1}, {2, 2}, {3, 3}, {3, 2}, {3, 1}}) {
    RodCase c = random_case(n, present, 17 + n * 5 + present);
    const VariationLayout V{n};
    const int count = 4;
    std::mt19937 rng(n + present);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Eigen::MatrixXd v(V.size(), count);
    for (int j = 0; j < v.size(); ++j) v.data()[j] = u(rng);
    c.data.variations = count;
    Eigen::VectorXd dy(c.data.layout.size()), dy_plain(c.data.layout.size());
    Eigen::MatrixXd dv(V.size(), count);
    const double s = 0.031;
    rod_rhs_with_variations(c.data, s, c.y.data(), dy.data(), v.data(), dv.data());
    rod_rhs(c.data, s, c.y.data(), dy_plain.data());
    EXPECT_EQ((dy - dy_plain).norm(), 0.0) << "the nominal copy changed, n = " << n;
    for (int j = 0; j < count; ++j) {
      const Eigen::VectorXd fd = difference_derivative(c, v.col(j), s);
      EXPECT_LT((dv.col(j) - fd).norm(), 1e-6 * (1.0 + fd.norm()))
          << "n = " << n << ", tubes present " << present << ", field " << j << "\nanalytic " << dv.col(j).transpose()
          << "\ndifference " << fd.transpose();
    }
  }
}

TEST(Rod, ReversedVariationsChangeSign) {
  RodCase c = random_case(2, 2, 5);
  const VariationLayout V{2};
  const int dim = c.data.layout.size(), size = dim + 2 * V.size();
  std::vector<double> y(size, 0.3), forward(size), backward(size);
  std::copy(c.y.data(), c.y.data() + dim, y.begin());
  c.data.variations = 2;
  c.data.s_flip = 0.1;
  SUNContext ctx = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &ctx), 0);
  N_Vector Y = N_VMake_Serial(size, y.data(), ctx), F = N_VMake_Serial(size, forward.data(), ctx),
           B = N_VMake_Serial(size, backward.data(), ctx);
  sundials_rhs(0.04, Y, F, &c.data);
  c.data.reverse = true;
  sundials_rhs(0.1 - 0.04, Y, B, &c.data);
  for (int i = 0; i < size; ++i) EXPECT_DOUBLE_EQ(backward[i], -forward[i]) << "entry " << i;
  N_VDestroy(Y);
  N_VDestroy(F);
  N_VDestroy(B);
  SUNContext_Free(&ctx);
}

TEST(Rod, UnloadedVariationsAreTheFullOnesWithoutMoments) {
  // With no force and no moment in the nominal, variations without a moment part keep none:
  // the fields without moments (VariationLayout::without_moments) and the torsion state's
  // fields (TorsionLayout) are the full linearisation's parts, and the torsion state's
  // right-hand side is the full one's tail.
  for (const auto& [n, present] : {std::pair{1, 1}, {2, 2}, {3, 3}, {3, 2}}) {
    RodCase c = random_case(n, present, 41 + n * 7 + present);
    c.section.n_mid.setZero();
    c.section.w.setZero();
    const CosseratLayout& L = c.data.layout;
    c.y.segment<3>(L.m).setZero();
    const VariationLayout V{n}, W = VariationLayout::without_moments(n);
    const TorsionLayout T{n};
    const int count = 3;
    std::mt19937 rng(3 * n + present);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Eigen::MatrixXd v = Eigen::MatrixXd::Zero(V.size(), count), w(W.size(), count), t(T.size(), count);
    for (int j = 0; j < count; ++j) {
      for (int k = 0; k < V.size(); ++k)
        if (k < V.m || k >= V.theta) v(k, j) = u(rng);  // no moment part
      w.col(j) << v.col(j).head<3>(), v.col(j).tail(2 * n);
      t.col(j) = v.col(j).tail(2 * n);
    }
    const double s = 0.02;
    Eigen::VectorXd dy(L.size()), dy_w(L.size());
    Eigen::MatrixXd dv(V.size(), count), dw(W.size(), count), dt(T.size(), count);
    c.data.variations = count;
    rod_rhs_with_variations(c.data, s, c.y.data(), dy.data(), v.data(), dv.data());
    c.data.unloaded = true;
    rod_rhs_with_variations(c.data, s, c.y.data(), dy_w.data(), w.data(), dw.data());
    c.data.unloaded = false;
    c.data.torsion = true;
    Eigen::VectorXd yt = c.y.tail(2 * n), state(T.size() * (1 + count)), rate(T.size() * (1 + count));
    state << yt, Eigen::Map<const Eigen::VectorXd>(t.data(), t.size());
    state_rhs(c.data, s, state.data(), rate.data());
    EXPECT_EQ((dy_w - dy).norm(), 0.0) << "n = " << n;
    EXPECT_LT((rate.head(2 * n) - dy.tail(2 * n)).norm(), 1e-14 * (1.0 + dy.norm())) << "n = " << n;
    for (int j = 0; j < count; ++j) {
      EXPECT_LT(dv.col(j).segment<3>(V.m).norm(), 1e-15) << "a moment variation appeared, field " << j;
      Eigen::VectorXd expect_w(W.size());
      expect_w << dv.col(j).head<3>(), dv.col(j).tail(2 * n);
      EXPECT_LT((dw.col(j) - expect_w).norm(), 1e-13 * (1.0 + expect_w.norm())) << "n = " << n << ", field " << j;
      EXPECT_LT((rate.segment(T.size() * (1 + j), T.size()) - dv.col(j).tail(2 * n)).norm(), 1e-13 * (1.0 + dv.norm()))
          << "torsion field " << j << ", n = " << n;
    }
  }
}
