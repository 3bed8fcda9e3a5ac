// Association of detections with estimated (predicted) objects: the "object
// identification" of Bamrungthai & Sangveraphunsiri, "A PC-cluster based multi-camera
// system for real-time multiple objects tracking", section 5 (after its reference [8]):
// find the estimated objects (E_1, ..., E_nd), each an estimated object or the null
// object, that maximise the total reward
//
//   J = sum_i rho(D_i, E_i),  rho(D, E) = C / (d(D, E) + C),  rho(D, null) = C / (d_max + C),
//
// with each estimated object used at most once and no pair farther than d_max.
//
// Four solvers of that one problem:
//  - kPapers: the papers' best-first search exactly as published (track/best_first_search.h
//    runs it; this file says what a node is). Nodes (D_i, E_j); the open node with the
//    largest total reward is expanded into (D_{i+1}, E_m) for the null object and every
//    estimated object within d_max not used by an ancestor; children at depth n_d are
//    goals; stop when no node is open or max_goals goals exist; the best goal wins. Not
//    optimal in general (it stops at max_goals).
//  - kExact: the same search made A*: a node is ranked by its reward plus an admissible
//    upper bound of what is left (each remaining detection's best reward, ignoring
//    conflicts), so the first goal popped is optimal. Run per connected component of
//    the "within d_max" graph (the reward is a sum, so components are independent),
//    which keeps large scenes small. Falls back to the Hungarian solver on a component
//    whose search exceeds exact_max_nodes (flagged in the result), so it is always optimal.
//  - kHungarian: Kuhn-Munkres (shortest augmenting paths with potentials, O(n^2 m)) on
//    the n_d x (n_e + n_d) reward matrix whose last n_d columns are null objects.
//  - AssociateBruteForce: enumerates every assignment; for tests (n <= ~9).
//
// Distances are a n_d x n_e matrix (rows detections, columns estimated objects), >= 0;
// +infinity (or anything > d_max) forbids a pair. NaN or negative is a bug (CheckError).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/track/best_first_search.h"

namespace ocelli {

struct AssociationOptions {
  // C of rho = C / (d + C), in the units of the distances (px for 2-D tracks). It sets
  // how fast the reward falls with distance: rho = 1/2 at d = C. Default 5 px: about
  // the prediction error of a fast marker at 30 Hz.
  double C = 5.0;
  // d_max: the largest distance between a detection and its estimated object; farther
  // pairs are not created, and the null object earns C / (d_max + C). Default 25 px.
  double d_max = 25.0;
  // The papers' search stops once this many goals exist (step 6) and returns the best
  // one. Larger is closer to optimal and slower (docs/tracking.md has the rates).
  int max_goals = 10;
  // Node budget of the papers' search (a safety cap: as published it has none). When
  // it is hit the search returns its best goal so far (or completes its best partial
  // path with null objects) and the result says so.
  int64_t max_nodes = 1'000'000;
  // Node budget of the exact search, per connected component. Past it the component
  // is solved by Hungarian instead (same optimum, polynomial), flagged in the result.
  // Default 4096 (well under a millisecond): normal scenes need about one node per
  // detection, but dozens of markers all within d_max of each other make A* grow
  // exponentially, and such a frame must not stall the camera.
  int64_t exact_max_nodes = 4096;

  // Empty when valid, otherwise which field is wrong and why.
  std::string Validate() const;

  double Reward(double distance) const { return C / (distance + C); }
  double NullReward() const { return C / (d_max + C); }
  bool operator==(const AssociationOptions&) const = default;
};

// kPapersSearch is the older spelling of kPapers, kept for existing callers.
enum class AssociationMethod { kPapers, kExact, kHungarian, kPapersSearch = kPapers };
const char* AssociationMethodName(AssociationMethod method);  // "papers", "exact", "hungarian"
// Parses the names above; false if unknown.
bool ParseAssociationMethod(const std::string& name, AssociationMethod* method);

struct AssociationResult {
  std::vector<int> object_of_detection;  // column of the estimated object, -1 = null
  double total_reward = 0;               // J of that assignment
  int64_t nodes_expanded = 0;            // search nodes opened (0 for Hungarian)
  int64_t nodes_generated = 0;           // search nodes created (pool size)
  int goals_found = 0;                   // goals created (papers) / popped (exact: one
                                         // per component searched)
  bool budget_exhausted = false;         // max_nodes / exact_max_nodes was hit
};

// Owns the node pools and buffers, so repeated calls (one per frame) do not allocate
// once warmed up. Not thread-safe; use one per camera/thread.
class Associator {
 public:
  explicit Associator(const AssociationOptions& options);

  const AssociationOptions& options() const { return options_; }

  AssociationResult Solve(AssociationMethod method, const Eigen::MatrixXd& distances);
  AssociationResult PapersSearch(const Eigen::MatrixXd& distances);
  AssociationResult Exact(const Eigen::MatrixXd& distances);
  AssociationResult Hungarian(const Eigen::MatrixXd& distances);

 private:
  // A node's payload: the estimated object of detection depth - 1, -1 = null.
  using Tree = BestFirstTree<int32_t, BestFirstTies::kDeeperFirst>;

  void CheckDistances(const Eigen::MatrixXd& distances) const;
  // A* over the detections `rows` and objects `cols` (indices into distances); writes
  // the assignment into result. Returns false if the node budget ran out.
  bool SearchComponent(const Eigen::MatrixXd& distances, const std::vector<int>& rows,
                       AssociationResult* result);
  void HungarianOn(const Eigen::MatrixXd& distances, const std::vector<int>& rows,
                   const std::vector<int>& cols, std::vector<int>* object_of_detection);
  void MarkUsed(int32_t node, bool value);

  AssociationOptions options_;
  Tree tree_;                  // both searches' nodes and open list
  std::vector<uint8_t> used_;  // per estimated object, along the path being expanded
  // Candidates of each detection: objects within d_max, as (object, reward).
  std::vector<std::vector<std::pair<int, double>>> candidates_;
  std::vector<double> penalty_;  // per object, see SearchComponent
  std::vector<int> touched_;
  // Components (union-find over detections 0..nd-1 and objects nd..nd+ne-1).
  std::vector<int> parent_;
  std::vector<int> component_rows_, component_cols_, rows_, roots_;
  // Hungarian buffers.
  std::vector<double> cost_, u_, v_, minv_;
  std::vector<int> p_, way_;
  std::vector<uint8_t> visited_;
};

// Convenience: one call with a temporary Associator.
AssociationResult Associate(AssociationMethod method, const Eigen::MatrixXd& distances,
                            const AssociationOptions& options);

// Every assignment, for tests. Throws CheckError above 10 detections.
AssociationResult AssociateBruteForce(const Eigen::MatrixXd& distances,
                                      const AssociationOptions& options);

// J of a given assignment (checks it is feasible: objects used once, within d_max).
double AssignmentReward(const Eigen::MatrixXd& distances, const std::vector<int>& assignment,
                        const AssociationOptions& options);

}  // namespace ocelli
