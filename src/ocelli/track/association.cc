#include "ocelli/track/association.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "ocelli/util/check.h"

namespace ocelli {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

std::string AssociationOptions::Validate() const {
  if (!(std::isfinite(C) && C > 0)) {
    return "AssociationOptions.C must be > 0 and finite, got " + std::to_string(C);
  }
  if (!(std::isfinite(d_max) && d_max >= 0)) {
    return "AssociationOptions.d_max must be >= 0 and finite, got " + std::to_string(d_max);
  }
  if (max_goals < 1) {
    return "AssociationOptions.max_goals must be >= 1, got " + std::to_string(max_goals);
  }
  if (max_nodes < 1 || max_nodes > std::numeric_limits<int32_t>::max()) {
    return "AssociationOptions.max_nodes must be in [1, 2^31), got " + std::to_string(max_nodes);
  }
  if (exact_max_nodes < 1 || exact_max_nodes > std::numeric_limits<int32_t>::max()) {
    return "AssociationOptions.exact_max_nodes must be in [1, 2^31), got " +
           std::to_string(exact_max_nodes);
  }
  return "";
}

const char* AssociationMethodName(AssociationMethod method) {
  switch (method) {
    case AssociationMethod::kPapers:
      return "papers";
    case AssociationMethod::kExact:
      return "exact";
    case AssociationMethod::kHungarian:
      return "hungarian";
  }
  return "unknown";
}

bool ParseAssociationMethod(const std::string& name, AssociationMethod* method) {
  for (AssociationMethod m :
       {AssociationMethod::kPapers, AssociationMethod::kExact, AssociationMethod::kHungarian}) {
    if (name == AssociationMethodName(m)) {
      *method = m;
      return true;
    }
  }
  return false;
}

Associator::Associator(const AssociationOptions& options) : options_(options) {
  const std::string error = options_.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
}

AssociationResult Associator::Solve(AssociationMethod method, const Eigen::MatrixXd& distances) {
  switch (method) {
    case AssociationMethod::kPapers:
      return PapersSearch(distances);
    case AssociationMethod::kExact:
      return Exact(distances);
    case AssociationMethod::kHungarian:
      return Hungarian(distances);
  }
  OCELLI_CHECK_MSG(false, "unknown association method");
}

void Associator::CheckDistances(const Eigen::MatrixXd& distances) const {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  for (int j = 0; j < ne; ++j) {
    for (int i = 0; i < nd; ++i) {
      const double d = distances(i, j);
      OCELLI_CHECK_MSG(d >= 0,
                       "distance (" << i << ", " << j << ") = " << d << ": must be >= 0 or +inf");
    }
  }
}

// Builds candidates_ (objects within d_max of each detection, in column order) and
// checks the distances on the way.
static void BuildCandidates(const Eigen::MatrixXd& distances, const AssociationOptions& options,
                            std::vector<std::vector<std::pair<int, double>>>* candidates) {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  if (static_cast<int>(candidates->size()) < nd) candidates->resize(nd);
  for (int i = 0; i < nd; ++i) (*candidates)[i].clear();
  for (int j = 0; j < ne; ++j) {
    for (int i = 0; i < nd; ++i) {
      const double d = distances(i, j);
      OCELLI_CHECK_MSG(d >= 0,
                       "distance (" << i << ", " << j << ") = " << d << ": must be >= 0 or +inf");
      if (d <= options.d_max) (*candidates)[i].emplace_back(j, options.Reward(d));
    }
  }
}

void Associator::MarkUsed(int32_t node, bool value) {
  for (int32_t n = node; n >= 0; n = tree_.node(n).parent) {
    const int32_t object = tree_.node(n).payload;
    if (object >= 0) used_[object] = value;
  }
}

AssociationResult Associator::PapersSearch(const Eigen::MatrixXd& distances) {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  BuildCandidates(distances, options_, &candidates_);
  AssociationResult result;
  result.object_of_detection.assign(nd, -1);
  if (nd == 0) return result;
  used_.assign(ne, 0);
  const double null_reward = options_.NullReward();

  // 1) The initial node (phi, phi) with total reward 0.
  tree_.Clear();
  tree_.Add(-1, -1, 0.0, 0.0);
  // The best goal so far (the first of equal rewards): its parent and object.
  int32_t best_parent = -1;
  int32_t best_object = -1;
  double best_reward = -kInf;
  BestFirstOptions search;
  search.max_goals = options_.max_goals;
  search.max_nodes = options_.max_nodes;
  const BestFirstStats stats = RunBestFirstSearch(
      tree_, nd, search,
      [&](int32_t n, auto&& add) {
        // 3) Children (D_{i+1}, E_m) for the null object and every unused estimated
        //    object within d_max (the paper does not add nodes beyond d_max).
        const int i = tree_.node(n).depth;  // children assign detection i (D_{i+1})
        MarkUsed(n, true);
        add(-1, null_reward);
        for (const auto& [object, rho] : candidates_[i]) {
          if (!used_[object]) add(object, rho);
        }
        MarkUsed(n, false);
      },
      [&](int32_t parent, int32_t object, double reward) {
        if (best_parent < 0 || reward > best_reward) {
          best_parent = parent;
          best_object = object;
          best_reward = reward;
        }
      });
  result.nodes_expanded = stats.expanded;
  result.nodes_generated = stats.generated;
  result.goals_found = stats.goals;
  result.budget_exhausted = stats.budget_exhausted;
  // 7) The best goal, traced up its ancestors. Without any goal (budget ran out), the
  // partial path whose completion with null objects earns the most.
  int32_t end = best_parent;
  if (best_parent >= 0) {
    result.object_of_detection[nd - 1] = best_object;
    result.total_reward = best_reward;
  } else {
    double best = -kInf;
    for (int32_t m = 0; m < tree_.size(); ++m) {
      const double completed = tree_.node(m).reward + (nd - tree_.node(m).depth) * null_reward;
      if (completed > best) {
        best = completed;
        end = m;
      }
    }
    result.total_reward = tree_.node(end).reward + (nd - tree_.node(end).depth) * null_reward;
  }
  for (int32_t m = end; m > 0; m = tree_.node(m).parent) {
    result.object_of_detection[tree_.node(m).depth - 1] = tree_.node(m).payload;
  }
  return result;
}

bool Associator::SearchComponent(const Eigen::MatrixXd& distances, const std::vector<int>& rows,
                                 AssociationResult* result) {
  const int r = static_cast<int>(rows.size());
  const double null_reward = options_.NullReward();
  // Upper bound on what is left below a node: every remaining detection takes its best
  // reward among the objects still free on the path (or null), ignoring conflicts
  // between the remaining detections. It is admissible and consistent (a child's
  // reward never exceeds its detection's best free reward, and taking an object only
  // lowers the others' bounds), so the first goal popped is optimal. Per expansion it
  // is computed once (best and second-best free reward of each remaining detection);
  // the child that takes object j loses, for every remaining detection whose best was
  // j, the difference to its second best (penalty_[j]).
  if (penalty_.size() < used_.size()) penalty_.assign(used_.size(), 0.0);
  tree_.Clear();
  tree_.Add(-1, -1, 0.0, 0.0);  // the root is alone: its key does not matter
  while (tree_.has_open()) {
    const int32_t n = tree_.PopBest();
    const Tree::Node parent = tree_.node(n);
    if (parent.depth == r) {
      ++result->goals_found;
      for (int32_t m = n; m > 0; m = tree_.node(m).parent) {
        result->object_of_detection[rows[tree_.node(m).depth - 1]] = tree_.node(m).payload;
      }
      result->nodes_generated += tree_.size();
      return true;
    }
    if (static_cast<int64_t>(tree_.size()) + 1 +
            static_cast<int64_t>(candidates_[rows[parent.depth]].size()) >
        options_.exact_max_nodes) {
      result->nodes_generated += tree_.size();
      return false;
    }
    ++result->nodes_expanded;
    const int k = parent.depth;
    MarkUsed(n, true);
    double rest = 0;
    touched_.clear();
    for (int kk = k + 1; kk < r; ++kk) {
      double best1 = null_reward, best2 = null_reward;
      int arg1 = -1;
      for (const auto& [object, rho] : candidates_[rows[kk]]) {
        if (used_[object]) continue;
        if (rho > best1) {
          best2 = best1;
          best1 = rho;
          arg1 = object;
        } else if (rho > best2) {
          best2 = rho;
        }
      }
      rest += best1;
      if (arg1 >= 0) {
        penalty_[arg1] += best1 - best2;
        touched_.push_back(arg1);
      }
    }
    auto add_child = [&](int object, double rho, double bound) {
      const double reward = parent.reward + rho;
      tree_.Add(n, object, reward, reward + bound);
    };
    add_child(-1, null_reward, rest);
    for (const auto& [object, rho] : candidates_[rows[k]]) {
      if (!used_[object]) add_child(object, rho, rest - penalty_[object]);
    }
    for (int object : touched_) penalty_[object] = 0.0;
    MarkUsed(n, false);
  }
  OCELLI_CHECK_MSG(false, "A* ran out of nodes without a goal: impossible, null is always open");
}

AssociationResult Associator::Exact(const Eigen::MatrixXd& distances) {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  BuildCandidates(distances, options_, &candidates_);
  AssociationResult result;
  result.object_of_detection.assign(nd, -1);
  if (nd == 0) return result;
  used_.assign(ne, 0);
  penalty_.assign(ne, 0.0);

  // Connected components of detections and objects linked by pairs within d_max.
  parent_.resize(nd + ne);
  std::iota(parent_.begin(), parent_.end(), 0);
  auto find = [this](int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  };
  for (int i = 0; i < nd; ++i) {
    for (const auto& c : candidates_[i]) {
      const int a = find(i), b = find(nd + c.first);
      if (a != b) parent_[a] = b;
    }
  }
  // Detections with candidates, grouped by component (sorted by root, then index).
  std::vector<int>& order = component_rows_;
  order.clear();
  for (int i = 0; i < nd; ++i) {
    if (!candidates_[i].empty()) order.push_back(i);
  }
  std::vector<int>& roots = roots_;
  roots.assign(nd, -1);
  for (int i : order) roots[i] = find(i);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return roots[a] != roots[b] ? roots[a] < roots[b] : a < b; });
  std::vector<int>& rows = rows_;
  std::vector<int>& cols = component_cols_;
  for (size_t begin = 0; begin < order.size();) {
    size_t end = begin;
    while (end < order.size() && roots[order[end]] == roots[order[begin]]) ++end;
    rows.assign(order.begin() + begin, order.begin() + end);
    if (!SearchComponent(distances, rows, &result)) {
      result.budget_exhausted = true;
      cols.clear();
      for (int j = 0; j < ne; ++j) {
        if (find(nd + j) == roots[rows[0]]) cols.push_back(j);
      }
      HungarianOn(distances, rows, cols, &result.object_of_detection);
    }
    begin = end;
  }
  result.total_reward = AssignmentReward(distances, result.object_of_detection, options_);
  return result;
}

void Associator::HungarianOn(const Eigen::MatrixXd& distances, const std::vector<int>& rows,
                             const std::vector<int>& cols, std::vector<int>* object_of_detection) {
  // Minimise sum(1 - reward) over an n x m matrix, m = |cols| + n (n null columns);
  // the constant shift keeps every cost >= 0. A forbidden pair costs 1 (reward 0),
  // worse than a null column, which is always free: the optimum never uses one.
  const int n = static_cast<int>(rows.size());
  const int ne = static_cast<int>(cols.size());
  const int m = ne + n;
  if (n == 0) return;
  const double null_cost = 1.0 - options_.NullReward();
  cost_.resize(static_cast<size_t>(n) * m);
  for (int a = 0; a < n; ++a) {
    double* row = &cost_[static_cast<size_t>(a) * m];
    for (int b = 0; b < ne; ++b) {
      const double d = distances(rows[a], cols[b]);
      row[b] = d <= options_.d_max ? 1.0 - options_.Reward(d) : 1.0;
    }
    std::fill(row + ne, row + m, null_cost);
  }
  // Shortest augmenting paths with potentials (Kuhn 1955, Munkres 1957; the O(n^2 m)
  // form of Jonker & Volgenant). Index 0 is a sentinel row/column, so 1-based.
  u_.assign(n + 1, 0.0);
  v_.assign(m + 1, 0.0);
  p_.assign(m + 1, 0);
  way_.assign(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p_[0] = i;
    int j0 = 0;
    minv_.assign(m + 1, kInf);
    visited_.assign(m + 1, 0);
    do {
      visited_[j0] = 1;
      const int i0 = p_[j0];
      const double* row = &cost_[static_cast<size_t>(i0 - 1) * m];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (visited_[j]) continue;
        const double cur = row[j - 1] - u_[i0] - v_[j];
        if (cur < minv_[j]) {
          minv_[j] = cur;
          way_[j] = j0;
        }
        if (minv_[j] < delta) {
          delta = minv_[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (visited_[j]) {
          u_[p_[j]] += delta;
          v_[j] -= delta;
        } else {
          minv_[j] -= delta;
        }
      }
      j0 = j1;
    } while (p_[j0] != 0);
    do {
      const int j1 = way_[j0];
      p_[j0] = p_[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= ne; ++j) {
    if (p_[j] == 0) continue;
    const int det = rows[p_[j] - 1];
    // A forbidden pair can only tie with null when d_max makes the null reward 0; it
    // cannot (C > 0), but keep the output feasible regardless.
    (*object_of_detection)[det] = distances(det, cols[j - 1]) <= options_.d_max ? cols[j - 1] : -1;
  }
}

AssociationResult Associator::Hungarian(const Eigen::MatrixXd& distances) {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  CheckDistances(distances);
  AssociationResult result;
  result.object_of_detection.assign(nd, -1);
  rows_.resize(nd);
  component_cols_.resize(ne);
  std::iota(rows_.begin(), rows_.end(), 0);
  std::iota(component_cols_.begin(), component_cols_.end(), 0);
  HungarianOn(distances, rows_, component_cols_, &result.object_of_detection);
  result.total_reward = AssignmentReward(distances, result.object_of_detection, options_);
  result.goals_found = nd > 0 ? 1 : 0;
  return result;
}

AssociationResult Associate(AssociationMethod method, const Eigen::MatrixXd& distances,
                            const AssociationOptions& options) {
  Associator associator(options);
  return associator.Solve(method, distances);
}

AssociationResult AssociateBruteForce(const Eigen::MatrixXd& distances,
                                      const AssociationOptions& options) {
  const std::string error = options.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  OCELLI_CHECK_MSG(nd <= 10, "brute force is for tests: " << nd << " detections");
  std::vector<std::vector<std::pair<int, double>>> candidates;
  BuildCandidates(distances, options, &candidates);
  AssociationResult best;
  best.total_reward = -kInf;
  std::vector<int> current(nd, -1);
  std::vector<uint8_t> used(ne, 0);
  const double null_reward = options.NullReward();
  // Depth-first over every feasible assignment; keeps the first strictly best one.
  auto recurse = [&](auto&& self, int i, double reward) -> void {
    if (i == nd) {
      ++best.goals_found;
      if (reward > best.total_reward) {
        best.total_reward = reward;
        best.object_of_detection = current;
      }
      return;
    }
    ++best.nodes_expanded;
    current[i] = -1;
    self(self, i + 1, reward + null_reward);
    for (const auto& [object, rho] : candidates[i]) {
      if (used[object]) continue;
      used[object] = 1;
      current[i] = object;
      self(self, i + 1, reward + rho);
      used[object] = 0;
    }
    current[i] = -1;
  };
  recurse(recurse, 0, 0.0);
  return best;
}

double AssignmentReward(const Eigen::MatrixXd& distances, const std::vector<int>& assignment,
                        const AssociationOptions& options) {
  const int nd = static_cast<int>(distances.rows());
  const int ne = static_cast<int>(distances.cols());
  OCELLI_CHECK_EQ(static_cast<int>(assignment.size()), nd);
  std::vector<uint8_t> used(ne, 0);
  double total = 0;
  for (int i = 0; i < nd; ++i) {
    const int j = assignment[i];
    if (j < 0) {
      total += options.NullReward();
      continue;
    }
    OCELLI_CHECK_LT(j, ne);
    OCELLI_CHECK_MSG(!used[j], "estimated object " << j << " used twice");
    used[j] = 1;
    const double d = distances(i, j);
    OCELLI_CHECK_MSG(d <= options.d_max, "pair (" << i << ", " << j << ") beyond d_max: " << d);
    total += options.Reward(d);
  }
  return total;
}

}  // namespace ocelli
