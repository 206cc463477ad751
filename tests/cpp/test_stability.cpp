// Elastic stability of Cosserat equilibria (cosserat/stability_pass.hpp, the branch
// search in solver.hpp) against independent references: the analytic two-tube torsion
// bifurcation, and the Rayleigh-Ritz second variation of the energy (energy_reference.hpp).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "ctrforce/cosserat.hpp"
#include "energy_reference.hpp"
#include "test_support.hpp"

using namespace ctrforce;

namespace {

CosseratOptions no_branch_selection() {
  CosseratOptions o;
  o.stable_branch = false;
  return o;
}

/// The robot: paper Table 1 (two-tube prototype) with both precurvatures +5 %.
Robot two_tube_prototype() {
  Robot r;
  r.tubes = {test::tube(0.515e-3, 0.385e-3, 0.165, 0.125, 6.46 * 1.05, 70e9, 26.3e9),
             test::tube(0.76e-3, 0.55e-3, 0.105, 0.065, 6.2 * 1.05, 70e9, 26.3e9)};
  return r;
}
Actuation planar_q() { return test::make_q({0, 0}, {0.095, 0.055}); }
Loads hung(double mass_kg, const Actuation& q) {
  return Loads::tip(Eigen::Vector3d(-9.81 * mass_kg, 0, 0), q.robot_length());
}

}  // namespace

TEST(Stability, TwoTubeTorsionMarginIsTheAnalyticJacobiField) {
  const double L = 0.1;
  for (double lambda : {1.0, 1.4, 1.5, 1.65, 1.8, 2.5}) {
    const Robot robot = test::torsion_pair(lambda, L);
    CosseratSolver solver(robot, no_branch_selection());
    const Actuation q = test::make_q({kPi, 0}, {L, L});
    const CosseratResult r = solver.solve(q, Loads::none());
    ASSERT_TRUE(r.stability.computed);
    // D(s) = cos(sqrt(c) s) is decreasing on [0, L] for lambda <= pi: its minimum is at the tip.
    EXPECT_NEAR(r.stability.margin, std::cos(lambda), 1e-4) << "lambda = " << lambda;
    EXPECT_EQ(r.stability.stable, lambda < kPi / 2) << "lambda = " << lambda;
    EXPECT_EQ(r.stability.conjugate_points, lambda < kPi / 2 ? 0 : 1);
    const double rr = test::EnergyReference(robot, q, Loads::none(), r).smallest_eigenvalue();
    EXPECT_EQ(rr > 0, lambda < kPi / 2) << "Rayleigh-Ritz " << rr << " at lambda = " << lambda;
  }
}

TEST(Stability, UnstableTorsionalEquilibriumHasStableTwistedNeighbours) {
  const double L = 0.1;
  const Robot robot = test::torsion_pair(2.0, L);
  const Actuation q = test::make_q({kPi, 0}, {L, L});
  CosseratSolver solver(robot);
  const auto all = solver.equilibria(q, Loads::none());
  int stable = 0, unstable = 0;
  for (const auto& e : all) (e.stability.stable ? stable : unstable)++;
  EXPECT_GE(stable, 1);
  EXPECT_GE(unstable, 1);
  const CosseratResult chosen = solver.solve(q, Loads::none());  // default: stable branch
  EXPECT_TRUE(chosen.stability.stable);
  EXPECT_GT(std::abs(chosen.twist(0, chosen.twist.cols() - 1) - chosen.twist(1, chosen.twist.cols() - 1) - kPi), 0.1)
      << "the stable equilibria are twisted away from psi = pi";
}

TEST(Stability, PlanarTwoTubeUnderAHungWeight) {
  // The case: at alpha = 0 the planar equilibrium is stable under 5 g and unstable under
  // 20 g (two twisted stable equilibria beside it, of lower energy).
  const Robot robot = two_tube_prototype();
  const Actuation q = planar_q();
  CosseratSolver solver(robot, no_branch_selection());
  const CosseratResult light = solver.solve(q, hung(0.005, q));
  EXPECT_TRUE(light.stability.stable);
  EXPECT_NEAR(light.tip_position().y(), 0.0, 1e-9);
  EXPECT_GT(test::EnergyReference(robot, q, hung(0.005, q), light).smallest_eigenvalue(), 0);

  const CosseratResult planar = solver.solve(q, hung(0.02, q));
  EXPECT_NEAR(planar.tip_position().y(), 0.0, 1e-9);
  EXPECT_FALSE(planar.stability.stable);
  EXPECT_LT(planar.stability.margin, 0.0);
  EXPECT_EQ(planar.stability.conjugate_points, 1);
  EXPECT_LT(test::EnergyReference(robot, q, hung(0.02, q), planar).smallest_eigenvalue(), 0);

  const auto all = solver.equilibria(q, hung(0.02, q));
  ASSERT_GE(all.size(), 3u);
  int twisted = 0;
  for (const auto& e : all) {
    const double rr = test::EnergyReference(robot, q, hung(0.02, q), e).smallest_eigenvalue();
    EXPECT_EQ(e.stability.stable, rr > 0) << "margin " << e.stability.margin << ", Rayleigh-Ritz " << rr;
    if (e.stability.stable) {
      ++twisted;
      EXPECT_GT(std::abs(e.tip_position().y()), 5e-3);
      EXPECT_LT(e.energy, planar.energy);
    }
  }
  EXPECT_EQ(twisted, 2) << "mirror images";
}

TEST(Stability, EnergyIsTheIndependentFunctionalAndStationary) {
  // The solver's energy is the discretised functional's at the solution, and the solution is a
  // stationary point of it: the first variation vanishes (to discretisation error).
  const Robot robot = two_tube_prototype();
  const Actuation q = planar_q();
  CosseratSolver solver(robot, no_branch_selection());
  const CosseratResult r = solver.solve(q, hung(0.02, q));
  const test::EnergyReference ref(robot, q, hung(0.02, q), r);
  const double E = ref.energy(Eigen::VectorXd::Zero(ref.parameter_count()));
  EXPECT_NEAR(r.energy, E, 1e-3 * std::abs(E));
  const Eigen::MatrixXd H = ref.hessian();
  const Eigen::VectorXd g = ref.gradient();
  // |g| against the size of the second variation along unit mode steps.
  EXPECT_LT(g.norm(), 1e-3 * H.diagonal().cwiseAbs().maxCoeff());
}

TEST(Stability, RandomConfigurationsAgreeWithTheEnergyCriterion) {
  const Robot robot = test::table2_robot();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  CosseratSolver solver(robot, no_branch_selection());
  int compared = 0, unstable = 0;
  for (int k = 0; k < 16; ++k) {
    Eigen::VectorXd alpha(3), beta(3);
    for (int i = 0; i < 3; ++i) alpha(i) = (2 * U(rng) - 1) * kPi;
    beta(0) = 0.10 + 0.12 * U(rng);
    beta(1) = std::min(beta(0), 0.05 + 0.09 * U(rng));
    beta(2) = std::min(beta(1), 0.02 + 0.05 * U(rng));
    const Actuation q(alpha, beta);
    const Eigen::Vector3d f = Eigen::Vector3d::Random().normalized() * ((k < 8 ? 0.3 : 1.5) * U(rng));
    const Loads loads = Loads::tip(f, q.robot_length());
    const CosseratResult r = solver.try_solve(q, loads);
    if (!r.converged() || std::abs(r.stability.margin) < 0.02) continue;  // near a threshold: no verdict
    // Rayleigh-Ritz bounds the lowest eigenvalue from above: a negative value proves
    // instability; a positive one against an unstable verdict is re-checked on more modes.
    double rr = test::EnergyReference(robot, q, loads, r).smallest_eigenvalue();
    if (rr > 0 && !r.stability.stable) rr = test::EnergyReference(robot, q, loads, r, 14).smallest_eigenvalue();
    EXPECT_EQ(r.stability.stable, rr > 0) << "case " << k << ": margin " << r.stability.margin << ", RR " << rr;
    ++compared;
    unstable += rr < 0;
  }
  EXPECT_GE(compared, 10);
  EXPECT_GE(unstable, 1) << "the sample should hold both verdicts";
}

TEST(Stability, AxiallyCompressedColumnLosesStabilityAtEulersLoad) {
  // One tube, straight, clamped: a purely axial dead load loses stability at pi^2 EI / (4 L^2)
  // in two planes at once, a double conjugate point the margin reports as ~0 (not stable).
  const double L = 0.1;
  Robot robot;
  robot.tubes = {test::tube(0.76e-3, 0.55e-3, 0.1, L, 0.0)};
  const double P_cr = kPi * kPi * robot.tubes[0].bending_stiffness() / (4 * L * L);
  const Actuation q = test::make_q({0}, {L});
  CosseratSolver solver(robot, no_branch_selection());
  for (double ratio : {0.5, 0.9, 1.2, 2.5}) {
    const Loads loads = Loads::tip(Eigen::Vector3d(0, 0, -ratio * P_cr), L);
    const CosseratResult r = solver.solve(q, loads);
    EXPECT_NEAR(r.tip_position().z(), L, 1e-9);  // the straight equilibrium
    EXPECT_EQ(r.stability.stable, ratio < 1) << "P / P_cr = " << ratio << ", margin " << r.stability.margin;
    if (ratio < 1) {
      EXPECT_NEAR(r.stability.margin, std::pow(std::cos(kPi / 2 * std::sqrt(ratio)), 2), 1e-3);  // rtol 1e-4 pass
    }
    const double rr = test::EnergyReference(robot, q, loads, r).smallest_eigenvalue();
    EXPECT_EQ(rr > 0, ratio < 1) << "Rayleigh-Ritz " << rr;
  }
}

TEST(Stability, StableBranchSelection) {
  const Robot robot = two_tube_prototype();
  const Actuation q = planar_q();
  CosseratSolver solver(robot);  // defaults: stability_check and stable_branch on
  const CosseratResult r = solver.solve(q, hung(0.02, q));
  EXPECT_TRUE(r.stability.stable);
  EXPECT_GT(std::abs(r.tip_position().y()), 5e-3);
  EXPECT_NE(r.message.find("stable branch"), std::string::npos) << r.message;

  CosseratOptions one_start;
  one_start.branch_starts = 1;  // only the cold guess: it lands on the planar state
  CosseratSolver stingy(robot, one_start);
  const CosseratResult fail = stingy.try_solve(q, hung(0.02, q));
  EXPECT_FALSE(fail.converged());
  EXPECT_NE(fail.message.find("only unstable equilibria found"), std::string::npos) << fail.message;
  EXPECT_THROW(stingy.solve(q, hung(0.02, q)), ConvergenceError);

  CosseratOptions off;
  off.stability_check = false;
  const CosseratResult unchecked = CosseratSolver(robot, off).solve(q, hung(0.02, q));
  EXPECT_FALSE(unchecked.stability.computed);
  EXPECT_NEAR(unchecked.tip_position().y(), 0.0, 1e-9);
}

namespace {

/// Solves a warm path twice, with stability_reuse on (the default) and off, and compares every
/// verdict. `step(k)` gives sample k's actuation and loads.
struct PathComparison {
  int carried = 0, samples = 0, disagreements = 0;
  double lowest_carried_margin = 1.0;  // the fresh margin where a verdict was carried
};

template <typename Step>
PathComparison compare_along(const Robot& robot, int samples, Step&& step) {
  CosseratOptions on = no_branch_selection(), off = no_branch_selection();
  off.stability_reuse = false;
  CosseratSolver a(robot, on), b(robot, off);
  PathComparison out;
  CosseratResult ra, rb;
  for (int k = 0; k < samples; ++k) {
    const auto [q, loads] = step(k);
    ra = k == 0 ? a.solve(q, loads) : a.solve(q, loads, ra.unknowns);
    rb = k == 0 ? b.solve(q, loads) : b.solve(q, loads, rb.unknowns);
    EXPECT_FALSE(rb.stability.carried);
    EXPECT_NEAR((ra.tip_position() - rb.tip_position()).norm(), 0.0, 1e-9) << "sample " << k;
    ++out.samples;
    out.disagreements += ra.stability.stable != rb.stability.stable;
    if (ra.stability.carried) {
      ++out.carried;
      out.lowest_carried_margin = std::min(out.lowest_carried_margin, rb.stability.margin);
    }
  }
  return out;
}

}  // namespace

TEST(Stability, OneSearchGivesTheAnswerAndTheList) {
  // `shape --all-equilibria`: the solve that also lists the equilibria returns what solve()
  // does and lists what equilibria() does, from one search, whether the first solution is
  // stable (5 g) or not (20 g: the search picks a twisted one).
  const Robot robot = two_tube_prototype();
  const Actuation q = planar_q();
  for (double mass : {0.005, 0.02}) {
    CosseratSolver listing(robot), plain(robot), search(robot);
    std::vector<CosseratResult> all;
    const CosseratResult both = listing.solve(q, hung(mass, q), all);
    const CosseratResult alone = plain.solve(q, hung(mass, q));
    const std::vector<CosseratResult> listed = search.equilibria(q, hung(mass, q));
    EXPECT_NEAR((both.tip_position() - alone.tip_position()).norm(), 0.0, 1e-12) << mass << " kg";
    EXPECT_EQ(both.message, alone.message);
    ASSERT_EQ(all.size(), listed.size()) << mass << " kg";
    int chosen = 0;
    for (std::size_t k = 0; k < all.size(); ++k) {
      EXPECT_NEAR((all[k].tip_position() - listed[k].tip_position()).norm(), 0.0, 1e-12);
      EXPECT_EQ(all[k].stability.stable, listed[k].stability.stable);
      chosen += (all[k].tip_position() - both.tip_position()).norm() < 1e-9;
    }
    EXPECT_EQ(chosen, 1) << "the answer is one of the listed equilibria";
  }
}

TEST(Stability, CarriedVerdictsAgreeWithFreshTests) {
  // A fold (the torsion pair, lambda = 2, rotated towards its snap), a buckling load (the
  // clamped column up to 1.5 Euler loads) and the paper's path under a tip force: every carried
  // verdict equals the fresh test's, and none is carried where the fresh margin is small.
  const double L = 0.1;
  double c = 0;
  const Robot pair = test::torsion_pair(2.0, L, &c);
  const auto fold = compare_along(pair, 120, [&](int k) {
    return std::make_pair(test::make_q({kPi * k / 119.0, 0}, {L, L}), Loads::none());
  });
  Robot column;
  column.tubes = {test::tube(0.76e-3, 0.55e-3, 0.1, L, 0.0)};
  const double P_cr = kPi * kPi * column.tubes[0].bending_stiffness() / (4 * L * L);
  const auto buckling = compare_along(column, 150, [&](int k) {
    return std::make_pair(test::make_q({0}, {L}), Loads::tip(Eigen::Vector3d(0, 0, -1.5 * P_cr * k / 149.0), L));
  });
  const auto path = compare_along(test::table2_robot(), 200, [&](int k) {
    const Actuation q = ctrforce::testing::paper_path(k / 199.0);
    return std::make_pair(q, Loads::tip(Eigen::Vector3d(0, 0.02, 0), q.robot_length()));
  });
  for (const auto* r : {&fold, &buckling, &path}) {
    EXPECT_EQ(r->disagreements, 0);
    EXPECT_GT(r->lowest_carried_margin, 0.05);
  }
  EXPECT_GT(path.carried, path.samples / 2) << "the verdict is carried along a smooth path";
  EXPECT_GT(buckling.carried, 0);
  EXPECT_LT(buckling.carried, buckling.samples - 30) << "tested near the Euler load";
}

TEST(Stability, ColdStartsAndReuseOffAlwaysTest) {
  const Robot robot = test::table2_robot();
  const Actuation q = ctrforce::testing::paper_path(0.3);
  CosseratSolver solver(robot);
  const CosseratResult first = solver.solve(q, Loads::none());
  EXPECT_FALSE(first.stability.carried);
  EXPECT_FALSE(solver.solve(q, Loads::none()).stability.carried) << "a cold solve is tested";
  CosseratResult r = solver.solve(ctrforce::testing::paper_path(0.301), Loads::none(), first.unknowns);
  EXPECT_FALSE(r.stability.carried) << "the first warm step measures the margin's rate";
  const double tested = r.stability.margin;
  r = solver.solve(ctrforce::testing::paper_path(0.302), Loads::none(), r.unknowns);
  EXPECT_TRUE(r.stability.carried) << "the next small step carries it";
  EXPECT_EQ(r.stability.margin, tested);
  CosseratOptions off;
  off.stability_reuse = false;
  CosseratSolver every(robot, off);
  r = every.solve(q, Loads::none());
  for (int k = 0; k < 5; ++k) {
    r = every.solve(q, Loads::none(), r.unknowns);
    EXPECT_FALSE(r.stability.carried);
  }
}
