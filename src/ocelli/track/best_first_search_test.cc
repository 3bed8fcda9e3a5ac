// The generic best-first search on a small layered problem against brute force: choose
// one of `width` options in each of `depth` layers; option o of layer k earns a reward
// from a table (a few distinct values, so ties happen). Truths:
//   - with max_goals above the number of leaves the search reaches every leaf once, and
//     its best goal is the brute-force maximum;
//   - every node it opens is the best open node by (reward, tie rule), checked against
//     an independent list of the open nodes;
//   - it stops after the expansion that reaches max_goals, and at the node budget.
#include "ocelli/track/best_first_search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace ocelli {
namespace {

struct Problem {
  int depth = 0;
  int width = 0;
  std::vector<double> reward;  // [layer * width + option]
  double Rho(int layer, int option) const { return reward[layer * width + option]; }
};

Problem MakeProblem(int depth, int width, uint32_t seed) {
  Problem p;
  p.depth = depth;
  p.width = width;
  std::mt19937 rng(seed);
  // Dyadic values: sums of a few are exact, so equal paths tie exactly.
  std::uniform_int_distribution<int> u(1, 4);
  for (int i = 0; i < depth * width; ++i) p.reward.push_back(u(rng) * 0.125);
  return p;
}

double BruteForceBest(const Problem& p, int layer = 0) {
  if (layer == p.depth) return 0;
  double best = -INFINITY;
  for (int o = 0; o < p.width; ++o)
    best = std::max(best, p.Rho(layer, o) + BruteForceBest(p, layer + 1));
  return best;
}

template <BestFirstTies Ties>
void CheckAgainstBruteForce(const Problem& p) {
  using Tree = BestFirstTree<int, Ties>;
  Tree tree;
  tree.Add(-1, -1, 0.0, 0.0);
  struct Open {
    double reward;
    int depth;
    int node;
  };
  std::vector<Open> open = {{0.0, 0, 0}};  // the reference open list
  auto better = [](const Open& a, const Open& b) {
    if (a.reward != b.reward) return a.reward > b.reward;
    if (Ties == BestFirstTies::kDeeperFirst && a.depth != b.depth) return a.depth > b.depth;
    return a.node < b.node;
  };
  double best_goal = -INFINITY;
  std::vector<int> best_path;
  BestFirstOptions options;
  options.max_goals = 1 << 30;
  const BestFirstStats stats = RunBestFirstSearch(
      tree, p.depth, options,
      [&](int32_t n, auto&& add) {
        // The node opened is the best of the reference open list.
        size_t top = 0;
        for (size_t i = 1; i < open.size(); ++i) {
          if (better(open[i], open[top])) top = i;
        }
        ASSERT_EQ(open[top].node, n);
        open.erase(open.begin() + top);
        const int layer = tree.node(n).depth;
        for (int o = 0; o < p.width; ++o) {
          const int32_t before = tree.size();
          add(o, p.Rho(layer, o));
          if (tree.size() > before) {
            open.push_back({tree.node(before).reward, tree.node(before).depth, before});
          }
        }
      },
      [&](int32_t parent, int option, double reward) {
        if (reward > best_goal) {
          best_goal = reward;
          best_path = {option};
          for (int32_t m = parent; m > 0; m = tree.node(m).parent) {
            best_path.insert(best_path.begin(), tree.node(m).payload);
          }
        }
      });
  const int64_t leaves = static_cast<int64_t>(std::pow(p.width, p.depth));
  EXPECT_EQ(stats.goals, leaves);
  EXPECT_TRUE(open.empty());
  EXPECT_FALSE(stats.budget_exhausted);
  // Every inner node is opened once; all nodes and goals: 1 + w + ... + w^depth.
  int64_t inner = 0, all = 0, level = 1;
  for (int k = 0; k <= p.depth; ++k, level *= p.width) {
    all += level;
    if (k < p.depth) inner += level;
  }
  EXPECT_EQ(stats.expanded, inner);
  EXPECT_EQ(stats.generated, all);
  // Dyadic rewards: the sums are exact, so equality is the right comparison.
  EXPECT_EQ(best_goal, BruteForceBest(p));
  ASSERT_EQ(static_cast<int>(best_path.size()), p.depth);
  double sum = 0;
  for (int k = 0; k < p.depth; ++k) sum += p.Rho(k, best_path[k]);
  EXPECT_EQ(sum, best_goal);
}

TEST(BestFirstSearch, ReachesEveryLeafInBestFirstOrderAndFindsTheOptimum) {
  for (uint32_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE(seed);
    const Problem p = MakeProblem(2 + seed % 3, 2 + seed % 2, seed);
    CheckAgainstBruteForce<BestFirstTies::kDeeperFirst>(p);
    CheckAgainstBruteForce<BestFirstTies::kOlderFirst>(p);
  }
}

TEST(BestFirstSearch, StopsAfterTheExpansionThatReachesMaxGoals) {
  const Problem p = MakeProblem(4, 3, 99);
  BestFirstTree<int, BestFirstTies::kDeeperFirst> tree;
  tree.Add(-1, -1, 0.0, 0.0);
  BestFirstOptions options;
  options.max_goals = 4;  // one expansion at the last layer makes 3 goals: two expansions
  int goals = 0;
  const BestFirstStats stats = RunBestFirstSearch(
      tree, p.depth, options,
      [&](int32_t n, auto&& add) {
        for (int o = 0; o < p.width; ++o) add(o, p.Rho(tree.node(n).depth, o));
      },
      [&](int32_t, int, double) { ++goals; });
  EXPECT_EQ(stats.goals, 6);
  EXPECT_EQ(goals, stats.goals);
  EXPECT_TRUE(tree.has_open());
}

TEST(BestFirstSearch, NodeBudgetStopsTheSearch) {
  const Problem p = MakeProblem(6, 3, 7);
  BestFirstTree<int, BestFirstTies::kDeeperFirst> tree;
  tree.Add(-1, -1, 0.0, 0.0);
  BestFirstOptions options;
  options.max_goals = 1 << 30;
  options.max_nodes = 50;
  const BestFirstStats stats = RunBestFirstSearch(
      tree, p.depth, options,
      [&](int32_t n, auto&& add) {
        for (int o = 0; o < p.width; ++o) add(o, p.Rho(tree.node(n).depth, o));
      },
      [](int32_t, int, double) {});
  EXPECT_TRUE(stats.budget_exhausted);
  EXPECT_EQ(stats.generated, options.max_nodes);
  EXPECT_EQ(tree.size() + stats.goals, options.max_nodes);
}

}  // namespace
}  // namespace ocelli
