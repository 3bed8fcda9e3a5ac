// The papers' best-first search, once, for the two problems that use it: the 2-D
// identification of detections with estimated objects (track/association.h; Bamrungthai
// & Sangveraphunsiri, "A PC-cluster based multi-camera system for real-time multiple
// objects tracking", section 5) and the multi-view correspondence, a search over cameras
// (recon/correspondence.h; the same paper, section 6).
//
// Both search a layered tree: a node at depth k has decided k things (the estimated
// object of detections 1..k, the detection of cameras 1..k), each child decides the
// next one and earns a reward rho (the papers' C / (d + C); the null object or phi earns
// C / (d_max + C)), and a node's total reward is the sum along its path. The search, in
// the papers' steps:
//   1) the initial node(s), total reward 0;
//   2) take the open node with the largest total reward;
//   3) create its children (the problem decides which: e.g. none beyond d_max);
//   4) a child's total reward is its parent's plus its rho;
//   5) a child at the goal depth is a goal: handed to the problem, never opened;
//   6) stop when no node is open or at least max_goals goals exist (checked after each
//      expansion, so the last expansion's goals all count);
//   7) the problem picks its answer from the goals it was handed, tracing each goal's
//      ancestors (node(parent).parent ...) for its path.
// What is left to the problem is what differs between the two: which children a node has
// and what their rho is (Expand), and what to do with a goal (OnGoal).
//
// BestFirstTree is the node pool and open list underneath, also used directly by the
// association's A* form (a key other than the reward, goals tested when popped).
//
// Ties between open nodes of equal key are broken deterministically by `Ties`; the two
// problems were published without a tie rule and each keeps the one it always had.
// Nothing allocates once the pool and heap have grown to a problem's size.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

namespace ocelli {

enum class BestFirstTies {
  kDeeperFirst,  // on equal keys the deeper node (closer to a goal), then the older
  kOlderFirst,   // on equal keys the older node (created first)
};

template <typename Payload, BestFirstTies Ties>
class BestFirstTree {
 public:
  struct Node {
    double reward;   // total reward of the path from its root
    int32_t parent;  // index of the parent node, -1 for a root
    int32_t depth;   // decisions on the path (0 for a root)
    Payload payload;
  };

  // Forgets the nodes (keeps the memory).
  void Clear() {
    pool_.clear();
    open_.clear();
  }
  // An open node: a root (parent -1, depth 0) or a child of `parent` (depth + 1). `key`
  // is what the open list maximises (the reward, or the reward plus a bound).
  int32_t Add(int32_t parent, const Payload& payload, double reward, double key) {
    const int32_t index = static_cast<int32_t>(pool_.size());
    const int32_t depth = parent < 0 ? 0 : pool_[parent].depth + 1;
    pool_.push_back({reward, parent, depth, payload});
    open_.push_back({key, depth, index});
    std::push_heap(open_.begin(), open_.end(), Less());
    return index;
  }
  bool has_open() const { return !open_.empty(); }
  // Removes and returns the open node of largest key (ties: see BestFirstTies).
  int32_t PopBest() {
    std::pop_heap(open_.begin(), open_.end(), Less());
    const int32_t n = open_.back().node;
    open_.pop_back();
    return n;
  }
  const Node& node(int32_t index) const { return pool_[index]; }
  // Nodes created since Clear (open or opened; goals handed to a problem are not nodes).
  int32_t size() const { return static_cast<int32_t>(pool_.size()); }

 private:
  struct OpenEntry {
    double key;
    int32_t depth;
    int32_t node;
  };
  // Heap order: the largest key on top.
  struct Less {
    bool operator()(const OpenEntry& a, const OpenEntry& b) const {
      if (a.key != b.key) return a.key < b.key;
      if constexpr (Ties == BestFirstTies::kDeeperFirst) {
        if (a.depth != b.depth) return a.depth < b.depth;
      }
      return a.node > b.node;
    }
  };

  std::vector<Node> pool_;
  std::vector<OpenEntry> open_;  // binary heap
};

struct BestFirstOptions {
  // Step 6: stop once this many goals exist (>= 1).
  int max_goals = 10;
  // Safety cap on the nodes and goals created (roots included); the papers have none.
  // When it is reached no further child is created and the search stops after the
  // current expansion. Node indices are 32-bit, hence the default.
  int64_t max_nodes = std::numeric_limits<int32_t>::max();
};

struct BestFirstStats {
  int64_t expanded = 0;   // nodes opened (step 2)
  int64_t generated = 0;  // nodes and goals created, roots included
  int goals = 0;          // goals handed to the problem
  bool budget_exhausted = false;
};

// The papers' search (steps 2-6 above) over the roots already added to `tree`:
//   expand(int32_t node, auto&& add): step 3, calls add(payload, rho) for every child of
//     tree.node(node), in the problem's order (which decides ties between children);
//   on_goal(int32_t parent, const Payload& payload, double reward): step 5, a child at
//     depth goal_depth with its total reward.
// Roots count towards `generated` as they were added. Returns what the search did.
template <typename Payload, BestFirstTies Ties, typename Expand, typename OnGoal>
BestFirstStats RunBestFirstSearch(BestFirstTree<Payload, Ties>& tree, int32_t goal_depth,
                                  const BestFirstOptions& options, Expand&& expand,
                                  OnGoal&& on_goal) {
  BestFirstStats stats;
  stats.generated = tree.size();
  while (tree.has_open()) {
    const int32_t n = tree.PopBest();
    ++stats.expanded;
    const double parent_reward = tree.node(n).reward;
    const bool children_are_goals = tree.node(n).depth + 1 == goal_depth;
    expand(n, [&](const Payload& payload, double rho) {
      if (stats.generated >= options.max_nodes) {
        stats.budget_exhausted = true;
        return;
      }
      ++stats.generated;
      const double reward = parent_reward + rho;
      if (children_are_goals) {
        ++stats.goals;
        on_goal(n, payload, reward);
      } else {
        tree.Add(n, payload, reward, reward);
      }
    });
    if (stats.goals >= options.max_goals || stats.budget_exhausted) break;
  }
  return stats;
}

}  // namespace ocelli
