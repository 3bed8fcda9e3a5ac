#include "ocelli/track/association.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A random association instance with n_d, n_e <= max_n. Two kinds, so that both easy
// and conflict-heavy cases occur:
//  - geometric: estimated objects uniform in a square of side L in [20, 120] px; each
//    object is detected with probability 0.85 at its position + N(0, sigma), sigma in
//    [0.5, 12] px; some clutter detections; then shuffled. Small L crowds the objects
//    within d_max of each other, which is where the search can go wrong.
//  - matrix: every distance uniform in [0, 1.6 d_max], 20 % of them +inf.
Eigen::MatrixXd RandomInstance(std::mt19937_64& rng, int max_n, const AssociationOptions& o) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> count(0, max_n);
  if (unit(rng) < 0.5) {
    const int ne = count(rng);
    const double side = 20 + 100 * unit(rng);
    const double sigma = 0.5 + 11.5 * unit(rng);
    std::normal_distribution<double> noise(0.0, sigma);
    std::vector<Eigen::Vector2d> objects(ne), detections;
    for (auto& p : objects) p = side * DrawVector2(unit, rng);
    for (const auto& p : objects) {
      if (unit(rng) < 0.85 && static_cast<int>(detections.size()) < max_n) {
        detections.push_back(p + DrawVector2(noise, rng));
      }
    }
    while (static_cast<int>(detections.size()) < max_n && unit(rng) < 0.3) {
      detections.push_back(side * DrawVector2(unit, rng));
    }
    std::shuffle(detections.begin(), detections.end(), rng);
    Eigen::MatrixXd d(detections.size(), ne);
    for (int i = 0; i < d.rows(); ++i) {
      for (int j = 0; j < ne; ++j) d(i, j) = (detections[i] - objects[j]).norm();
    }
    return d;
  }
  const int rows = count(rng);
  Eigen::MatrixXd d(rows, count(rng));
  for (int i = 0; i < d.rows(); ++i) {
    for (int j = 0; j < d.cols(); ++j) {
      d(i, j) = unit(rng) < 0.2 ? kInf : 1.6 * o.d_max * unit(rng);
    }
  }
  return d;
}

AssociationOptions TestOptions() {
  AssociationOptions o;
  o.C = 5;
  o.d_max = 25;
  return o;
}

// Ground truth: the brute-force optimum (every feasible assignment enumerated). A crowded
// 8 x 8 instance can outgrow the exact search's node budget, which then hands that
// component to Hungarian: still optimal, and rare (1 instance in 80,000 over 16 seeds of
// this test), so at most a few in these 10,000.
TEST(Association, ExactAndHungarianEqualBruteForceOn10000RandomInstances) {
  const AssociationOptions options = TestOptions();
  Associator associator(options);
  std::mt19937_64 rng(20261213);
  int exact_mismatch = 0, hungarian_mismatch = 0, exact_fallbacks = 0;
  int64_t exact_nodes = 0, brute_nodes = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const Eigen::MatrixXd d = RandomInstance(rng, 8, options);
    const AssociationResult brute = AssociateBruteForce(d, options);
    const AssociationResult exact = associator.Exact(d);
    const AssociationResult hungarian = associator.Hungarian(d);
    // Each result is a feasible assignment whose reward is what it claims.
    ASSERT_NEAR(AssignmentReward(d, exact.object_of_detection, options), exact.total_reward, 1e-12);
    ASSERT_NEAR(AssignmentReward(d, hungarian.object_of_detection, options), hungarian.total_reward,
                1e-12);
    exact_fallbacks += exact.budget_exhausted ? 1 : 0;
    if (std::abs(exact.total_reward - brute.total_reward) > 1e-9) ++exact_mismatch;
    if (std::abs(hungarian.total_reward - brute.total_reward) > 1e-9) ++hungarian_mismatch;
    exact_nodes += exact.nodes_expanded;
    brute_nodes += brute.nodes_expanded;
  }
  std::printf(
      "10000 instances: exact (A*) expanded %.1f nodes/instance, brute force %.1f; %d handed to "
      "Hungarian\n",
      exact_nodes / 1e4, brute_nodes / 1e4, exact_fallbacks);
  EXPECT_LE(exact_fallbacks, 3);
  EXPECT_EQ(exact_mismatch, 0);
  EXPECT_EQ(hungarian_mismatch, 0);
}

// The papers' search never beats the optimum; its result can only improve with more
// goals (same expansion order, the best of a superset of goals); with unlimited goals
// it is exhaustive and therefore optimal. The rates are printed for docs/tracking.md.
TEST(Association, PapersSearchOptimalityRate) {
  const AssociationOptions base = TestOptions();
  const std::vector<int> max_goals = {1, 2, 5, 10, 100, 1000, std::numeric_limits<int>::max()};
  std::vector<Associator> searches;
  for (int g : max_goals) {
    AssociationOptions o = base;
    o.max_goals = g;
    o.max_nodes = std::numeric_limits<int32_t>::max();  // no budget: the published search
    searches.emplace_back(o);
  }
  Associator exact(base);
  std::mt19937_64 rng(77);
  const int trials = 10000;
  std::vector<int> optimal(max_goals.size(), 0);
  std::vector<double> expanded(max_goals.size(), 0), loss(max_goals.size(), 0);
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::MatrixXd d = RandomInstance(rng, 8, base);
    const double best = exact.Exact(d).total_reward;
    double previous = -kInf;
    for (size_t k = 0; k < max_goals.size(); ++k) {
      const AssociationResult r = searches[k].PapersSearch(d);
      ASSERT_NEAR(AssignmentReward(d, r.object_of_detection, base), r.total_reward, 1e-12);
      ASSERT_LE(r.total_reward, best + 1e-9);
      ASSERT_GE(r.total_reward, previous - 1e-12) << "max_goals " << max_goals[k];
      previous = r.total_reward;
      if (r.total_reward >= best - 1e-9) ++optimal[k];
      expanded[k] += r.nodes_expanded;
      loss[k] += best - r.total_reward;
    }
  }
  for (size_t k = 0; k < max_goals.size(); ++k) {
    std::printf(
        "papers' search max_goals=%d: optimal in %.2f %% of %d instances, mean reward "
        "loss %.4f, %.1f nodes expanded/instance\n",
        max_goals[k], 100.0 * optimal[k] / trials, trials, loss[k] / trials, expanded[k] / trials);
  }
  EXPECT_EQ(optimal.back(), trials);   // exhaustive
  EXPECT_LT(optimal.front(), trials);  // and one goal is not enough on these instances
}

// Truth by hand (C = 5, d_max = 25, null reward 1/6): D0 is 0 px from E0 and 2 px
// from E1, D1 is 2 px from E0 and 20 px from E1. Greedy D0->E0, D1->E1 earns
// 1 + 0.2 = 1.2; the optimum D0->E1, D1->E0 earns 2 * 5/7 = 1.4286. The papers' search
// expands (D0, E0) first, whose two goals reach max_goals = 2 before the optimum.
TEST(Association, PapersSearchStopsEarlyExactDoesNot) {
  Eigen::MatrixXd d(2, 2);
  d << 0, 2, 2, 20;
  AssociationOptions o = TestOptions();
  o.max_goals = 2;
  const AssociationResult papers = Associate(AssociationMethod::kPapersSearch, d, o);
  EXPECT_EQ(papers.object_of_detection, (std::vector<int>{0, 1}));
  EXPECT_NEAR(papers.total_reward, 1.2, 1e-12);
  EXPECT_EQ(papers.goals_found, 2);
  EXPECT_EQ(papers.nodes_expanded, 2);
  for (AssociationMethod m : {AssociationMethod::kExact, AssociationMethod::kHungarian}) {
    const AssociationResult r = Associate(m, d, o);
    EXPECT_EQ(r.object_of_detection, (std::vector<int>{1, 0})) << AssociationMethodName(m);
    EXPECT_NEAR(r.total_reward, 10.0 / 7.0, 1e-12);
  }
  o.max_goals = 100;
  EXPECT_NEAR(Associate(AssociationMethod::kPapersSearch, d, o).total_reward, 10.0 / 7.0, 1e-12);
}

TEST(Association, EdgeCases) {
  const AssociationOptions o = TestOptions();
  for (AssociationMethod m : {AssociationMethod::kPapersSearch, AssociationMethod::kExact,
                              AssociationMethod::kHungarian}) {
    // No detections.
    EXPECT_TRUE(Associate(m, Eigen::MatrixXd(0, 3), o).object_of_detection.empty());
    // No estimated objects: all null.
    const AssociationResult none = Associate(m, Eigen::MatrixXd(3, 0), o);
    EXPECT_EQ(none.object_of_detection, (std::vector<int>{-1, -1, -1}));
    EXPECT_NEAR(none.total_reward, 3 * o.NullReward(), 1e-12);
    // Everything beyond d_max (one pair exactly at d_max is allowed and ties with null).
    Eigen::MatrixXd far(2, 2);
    far << 30, kInf, kInf, 26;
    EXPECT_EQ(Associate(m, far, o).object_of_detection, (std::vector<int>{-1, -1}));
    // More detections than objects.
    Eigen::MatrixXd tall(3, 1);
    tall << 4, 1, 3;
    EXPECT_EQ(Associate(m, tall, o).object_of_detection, (std::vector<int>{-1, 0, -1}));
    // Bad distances are a bug in the caller.
    Eigen::MatrixXd bad(1, 1);
    bad << -1;
    EXPECT_THROW(Associate(m, bad, o), CheckError);
    bad << std::nan("");
    EXPECT_THROW(Associate(m, bad, o), CheckError);
  }
}

TEST(Association, OptionsValidate) {
  AssociationOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.C = 0;
  EXPECT_NE(o.Validate().find("C must be > 0"), std::string::npos);
  o = {};
  o.d_max = -1;
  EXPECT_NE(o.Validate().find("d_max"), std::string::npos);
  o = {};
  o.max_goals = 0;
  EXPECT_NE(o.Validate().find("max_goals"), std::string::npos);
  o = {};
  o.exact_max_nodes = 0;
  EXPECT_NE(o.Validate().find("exact_max_nodes"), std::string::npos);
  o.max_goals = 0;
  EXPECT_THROW(Associator{o}, CheckError);
  AssociationMethod m;
  EXPECT_TRUE(ParseAssociationMethod("hungarian", &m));
  EXPECT_EQ(m, AssociationMethod::kHungarian);
  EXPECT_FALSE(ParseAssociationMethod("greedy", &m));
}

// A node budget too small for the search: the exact variant falls back to Hungarian on
// the component and stays optimal (truth: brute force); the papers' search says so.
TEST(Association, BudgetExhaustedStaysFeasibleAndExactStaysOptimal) {
  AssociationOptions o = TestOptions();
  o.max_nodes = 5;
  o.exact_max_nodes = 5;
  o.max_goals = 1000;
  std::mt19937_64 rng(3);
  int exhausted = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::MatrixXd d = RandomInstance(rng, 7, o);
    const AssociationResult brute = AssociateBruteForce(d, o);
    const AssociationResult exact = Associate(AssociationMethod::kExact, d, o);
    EXPECT_NEAR(exact.total_reward, brute.total_reward, 1e-9);
    const AssociationResult papers = Associate(AssociationMethod::kPapersSearch, d, o);
    EXPECT_NEAR(AssignmentReward(d, papers.object_of_detection, o), papers.total_reward, 1e-12);
    EXPECT_LE(papers.nodes_generated, o.max_nodes);
    exhausted += exact.budget_exhausted;
  }
  EXPECT_GT(exhausted, 10);
}

// Large scenes (200 markers, crowded): the exact variant equals Hungarian.
TEST(Association, ExactEqualsHungarianOnLargeScenes) {
  const AssociationOptions o = TestOptions();
  Associator associator(o);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 4.0);
  for (int trial = 0; trial < 5; ++trial) {
    const int n = 200;
    std::vector<Eigen::Vector2d> objects(n), detections;
    for (auto& p : objects) p = DrawVector2(unit, rng).cwiseProduct(Eigen::Vector2d(640, 480));
    for (const auto& p : objects) {
      if (unit(rng) < 0.9) detections.push_back(p + DrawVector2(noise, rng));
    }
    Eigen::MatrixXd d(detections.size(), n);
    for (int i = 0; i < d.rows(); ++i) {
      for (int j = 0; j < n; ++j) d(i, j) = (detections[i] - objects[j]).norm();
    }
    const AssociationResult exact = associator.Exact(d);
    const AssociationResult hungarian = associator.Hungarian(d);
    EXPECT_NEAR(exact.total_reward, hungarian.total_reward, 1e-9);
    EXPECT_FALSE(exact.budget_exhausted);
  }
}

// Pathological crowding (30 and 50 markers in a 40 px square, all within d_max of each
// other): A* would grow exponentially; the node budget hands the component to Hungarian,
// the result stays optimal (truth: Hungarian) and the budget is reported.
TEST(Association, CrowdedScenesFallBackToHungarianAndStayOptimal) {
  const AssociationOptions o = TestOptions();
  Associator associator(o);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 4.0);
  for (int n : {30, 50}) {
    std::vector<Eigen::Vector2d> objects(n);
    for (auto& p : objects) p = 40 * DrawVector2(unit, rng);
    Eigen::MatrixXd d(n, n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d det = objects[i] + DrawVector2(noise, rng);
      for (int j = 0; j < n; ++j) d(i, j) = (det - objects[j]).norm();
    }
    const AssociationResult exact = associator.Exact(d);
    EXPECT_NEAR(exact.total_reward, associator.Hungarian(d).total_reward, 1e-9);
    EXPECT_TRUE(exact.budget_exhausted) << n;
    EXPECT_LE(exact.nodes_generated, o.exact_max_nodes);
  }
}

}  // namespace
}  // namespace ocelli
