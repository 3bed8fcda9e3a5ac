// Multi-view correspondence: which 2-D observations of which cameras belong to one 3-D
// marker. Bamrungthai & Sangveraphunsiri, "A PC-cluster based multi-camera system for
// real-time multiple objects tracking", section 6: a best-first search over cameras,
// adapted from the 2-D identification of its section 5 (track/best_first_search.h runs
// both; this file says what a node, a child and a goal are here):
//
//   - The initial nodes are the estimated 3-D objects (the tracker's predicted markers,
//     with their MarkerIds) and the null object (a new marker).
//   - A node at camera j has children in camera j+1: an estimated object only takes
//     the detection whose 2-D track carries its id (Observation2d::marker_id), or none
//     (phi) if no detection does; the null object takes every detection, and phi.
//   - The reward of a child is rho = C / (d + C), d the distance of the detection's
//     world ray to the current intersection p(M) of the parent; phi gets d = d_max.
//     p(M) is the mean of the midpoints of the closest points of all ray pairs of the
//     path (geometry/triangulation.h, RayPairMidpoint).
//   - A node at the last camera is a goal; the search stops when no node is left or
//     max_goals goals exist. Goals count when the average distance of their rays to
//     p(M) is below goal_distance_threshold_mm and they have more than n_min cameras.
//
// What the paper leaves open, and what ocelli does (docs/reconstruction.md):
//   - p(M) before a path has two rays: the prediction for an estimated object; for the
//     null object the second ray's d is its closest distance to the first ray, and the
//     first ray has no reference (d = d_max, the reward of phi; ties go to the ray).
//   - Open nodes of equal total reward: the older first.
//   - Known markers adopt orphan detections near them (adopt_distance_mm, an addition).
//   - Each detection is used at most once: the valid goals are taken greedily by total
//     reward, skipping a goal that reuses a detection (or an estimated object) of a
//     goal already taken.
//
// Two forms (Method; names "papers" and "seeded", see ParseCorrespondenceMethod):
//   kPapers  the search above, literally: one heap-ordered best-first search over all
//            initial nodes, max_goals goals, then the greedy selection. Cost grows with
//            (detections per camera)^depth until max_goals; at most max_goals markers.
//   kSeeded  the same rules, computed without the search where it has no choice, and
//            seeded where it has: (1) an estimated object's path is unique (one child
//            per camera), so it is built directly (its rewards, which then decide
//            nothing, measured at its goal's p(M)); its goal is taken when valid (ids are
//            trusted first), after dropping its farthest rays while it misses the
//            distance threshold (drop_estimated_outliers); one without a valid goal
//            takes the best path of rays near its prediction (anchor_distance_mm).
//            (2) New markers grow from the unused detections: for a seed ray in camera
//            a, each unused ray of a later camera b within d_max of it starts a path;
//            the other cameras add the nearest unused ray within d_max of p(M), else phi
//            (the best child of the search's step 4), with children beyond d_max pruned
//            as in section 5. The best valid goal of the first camera b that yields one
//            is taken and its detections removed; then the next seed. Linear in the
//            detections per camera per grown marker, no max_goals limit.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/geometry/rigid3.h"
#include "ocelli/recon/triangulate.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/track/best_first_search.h"
#include "ocelli/util/ids.h"

namespace ocelli {

struct CorrespondenceOptions {
  // kPaper and kFast are the older spellings of kPapers and kSeeded, kept for existing
  // callers.
  enum class Method { kPapers, kSeeded, kPaper = kPapers, kFast = kSeeded };
  Method method = Method::kSeeded;
  // Reward constant C of rho = C / (d + C), mm. Sets how fast the reward falls with the
  // distance; 5 mm: a ray 5 mm off the intersection is worth half a perfect one.
  double c_mm = 5.0;
  // The distance given to phi (a camera that does not see the marker), mm; in kSeeded no
  // child farther than this is made. 20 mm: ~20 px at 1.2 m, far above triangulation
  // noise and below the spacing of markers.
  double d_max_mm = 20.0;
  // kPapers: the search stops after this many goals. kSeeded: unused.
  int max_goals = 1000;
  // A goal needs its rays, on average, closer than this to p(M), mm.
  double goal_distance_threshold_mm = 4.0;
  // A goal needs more than this many cameras (the papers' n_min). 1: two cameras do.
  int n_min_cameras = 1;
  // A new marker (the null object) needs more than this many cameras. With several
  // markers two rays almost always cross somewhere (epipolar ambiguity), so a new
  // marker takes a third camera by default; a known marker keeps going with two.
  int n_min_cameras_new = 2;
  // kSeeded: an estimated object's goal over the distance threshold drops its farthest
  // ray (while it has more than n_min + 1) instead of failing as a whole: one 2-D track
  // that took another marker's detection does not lose the marker.
  bool drop_estimated_outliers = true;
  // kSeeded: an estimated object without a valid goal takes the best path of rays within
  // this distance (mm) of its prediction, with its n_min (0 turns it off). A marker
  // whose 2-D tracks all restarted (after a merge in the images, say) keeps its id even
  // when only 2 cameras see it.
  double anchor_distance_mm = 30.0;
  // Both forms, after the search: a known marker not seen in a camera adopts that
  // camera's nearest unused detection carrying no known id within this distance (mm) of
  // its p(M); 0 turns it off. Without it a 2-D track that restarts (new Track2dId)
  // would never join its marker again: a lone detection cannot make a new marker and
  // an estimated object only takes detections with its id.
  double adopt_distance_mm = 4.0;
  // Ray pairs closer to parallel than this sine of their angle give no midpoint.
  double min_ray_sin_angle = 0.02;
  // The thresholds above (c_mm, d_max_mm, goal_distance_threshold_mm, adopt and anchor
  // distances) are floors at near range. A ray's distance to the true point is the
  // detection noise seen at the point's range: sd = sigma_px * (range / focal length in
  // px). Where gate_sigmas * sd exceeds goal_distance_threshold_mm (far cameras, noisy
  // detections) that ray's distances are divided by gate_sigmas * sd /
  // goal_distance_threshold_mm before they meet any of those thresholds, so all of them
  // grow with the noise and the geometry. sigma_px is set from
  // MarkerTrackerOptions::detection_sigma_px by the 3-D tracker. 0 keeps the fixed ones.
  double sigma_px = 0.3;
  double gate_sigmas = 3.0;
  std::string Validate() const;
  bool operator==(const CorrespondenceOptions&) const = default;
};

// "papers", "seeded".
const char* CorrespondenceMethodName(CorrespondenceOptions::Method method);
// Parses those names, and the older "paper" and "fast"; false if unknown.
bool ParseCorrespondenceMethod(const std::string& name, CorrespondenceOptions::Method* method);

// An estimated 3-D object: a marker the tracker knows and where it predicts it now.
struct PredictedMarker {
  MarkerId id;
  Eigen::Vector3d p_in_world = Eigen::Vector3d::Zero();  // mm
};

// One observation: the rig camera (index into Rig::cameras), the index of that camera
// in FrameSet::cameras, and the observation's index in its `observations`.
struct ObservationRef {
  int rig_camera = -1;
  int frame_camera = -1;
  int observation = -1;
};

struct CorrespondenceGroup {
  MarkerId marker_id;  // the estimated object's id; invalid for a new marker
  int begin = 0;       // [begin, end) in CorrespondenceResult::members, by rig camera
  int end = 0;
  double total_reward = 0;  // sum of rho over all cameras (phi included)
  // Average distance of the rays to p(M), each divided by its widening (see
  // CorrespondenceOptions::gate_sigmas): mm at near range.
  double mean_distance_mm = 0;
  Eigen::Vector3d intersection = Eigen::Vector3d::Zero();  // p(M) of the goal
  int size() const { return end - begin; }
};

struct CorrespondenceResult {
  std::vector<CorrespondenceGroup> groups;
  std::vector<ObservationRef> members;
  // Normalised undistorted coordinates (x/z, y/z) of each member, for the DLT.
  std::vector<Eigen::Vector2d> member_xy;
  // Statistics of the last Compute.
  int nodes = 0;                // search nodes made (kPapers) / paths grown (kSeeded)
  int goals = 0;                // goals reached
  int unknown_cameras = 0;      // frame-set cameras not in the rig (ignored)
  int unused_observations = 0;  // observations in no group
  std::span<const ObservationRef> Members(const CorrespondenceGroup& g) const {
    return std::span(members).subspan(g.begin, g.end - g.begin);
  }
  void Clear();
};

class MultiViewCorrespondence {
 public:
  // Keeps a reference to the rig: it must outlive this object. Throws CheckError on
  // invalid options.
  MultiViewCorrespondence(const Rig& rig, const CorrespondenceOptions& options);

  // Groups the observations of frame_set. `predicted` ids must be valid and distinct.
  // `result` is overwritten; its buffers and this object's are reused, so the steady
  // state allocates nothing. Deterministic.
  void Compute(const FrameSet& frame_set, std::span<const PredictedMarker> predicted,
               CorrespondenceResult* result);

  const CorrespondenceOptions& options() const { return options_; }
  // The detection noise the ray agreement widens with (the 3-D tracker's online
  // estimate); > 0.
  void set_sigma_px(double sigma_px);
  // The world ray of an observation of the last Compute (for the reconstructor).
  const Ray3d& RayOf(const ObservationRef& ref) const;
  // Its normalised undistorted coordinates (x/z, y/z), from the last Compute.
  const Eigen::Vector2d& NormalizedOf(const ObservationRef& ref) const;
  const std::vector<CameraProjector>& projectors() const { return projectors_; }

 private:
  struct Det {
    Ray3d ray;
    Eigen::Vector2d xy;  // normalised undistorted
    ObservationRef ref;
    int estimate = -1;  // index into predicted of its marker id, -1 if none
    bool used = false;
  };
  // A search node's payload; its depth is the number of cameras decided, its reward the
  // total reward of its path.
  struct Choice {
    int det = -1;     // -1: phi (or an initial node)
    int origin = -1;  // index into predicted, -1 for the null object
  };
  using Tree = BestFirstTree<Choice, BestFirstTies::kOlderFirst>;
  // A path under construction (kSeeded) or a goal being evaluated.
  struct Path {
    int n_rays = 0;
    int dets[kMaxTriangulationViews];
    int n_pairs = 0;
    Eigen::Vector3d sum_midpoints = Eigen::Vector3d::Zero();
    // kSeeded: the rays' least-squares point, accumulated as rays join (O(1) a ray where
    // the midpoints are O(rays)).
    RayLeastSquares nearest;
    double total = 0;
  };
  struct Goal {
    int origin = -1;
    double total = 0;
    double mean_distance = 0;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    int first_det = 0;  // [first_det, first_det + n_rays) in goal_dets_
    int n_rays = 0;
  };

  void Prepare(const FrameSet& frame_set, std::span<const PredictedMarker> predicted,
               CorrespondenceResult* result);
  double Reward(double d) const { return options_.c_mm / (d + options_.c_mm); }
  // How much wider than the mm thresholds camera c's statistical gate is at p (>= 1).
  double Widening(int c, const Eigen::Vector3d& p) const;
  // det's ray to p, divided by its widening.
  double Distance(int det, const Eigen::Vector3d& p) const;
  // Two rays' closest distance, divided by their mean widening at the midpoint.
  double PairDistance(int a, int b, const RayPairClosest& pair) const;
  // Adds det to the path: its midpoints with the rays already there (kPapers), or its
  // share of the least-squares point (kSeeded; the pairs are then only checked until
  // one is valid).
  void AddRay(Path* path, int det) const;
  // p(M) of a path; false if it has none (fewer than one valid pair, no prediction).
  // kPapers: the mean of the valid pairs' midpoints, as the papers define it, O(rays^2)
  // a path; kSeeded: the point closest to all its rays in least squares, which is the
  // midpoint for two rays and grows linearly with the cameras.
  bool Intersection(const Path& path, int origin, Eigen::Vector3d* p) const;
  // Distance of det's ray to the path's current intersection (see the header comment),
  // +inf if there is no usable reference (parallel or behind).
  double DistanceToPath(const Path& path, int origin, int det) const;
  // Fills goal from a finished path; returns whether it counts. rewards_at_goal: the
  // total reward is that of the rays' distances to the goal's p(M) (and phi for the
  // other cameras) instead of the path's.
  bool EvaluateGoal(const Path& path, int origin, Goal* goal, bool rewards_at_goal = false);
  void Emit(const Goal& goal, CorrespondenceResult* result);
  void ComputePapers(CorrespondenceResult* result);
  void ComputeSeeded(CorrespondenceResult* result);
  void PathOfNode(int node, Path* path) const;
  void AdoptOrphans(CorrespondenceResult* result);
  // Adds to a path with rays in cameras a and b the nearest unused ray within d_max of
  // p(M) in every other camera (phi if none); origin >= 0 skips other objects' ids.
  void CompletePath(Path* path, int a, int b, int origin) const;
  bool AnchoredGoal(int estimate, Goal* best);

  const Rig& rig_;
  CorrespondenceOptions options_;
  std::vector<CameraProjector> projectors_;
  std::vector<double> rad_per_px_;  // per rig camera, at the image centre
  // Per rig camera: the widening per mm of range, gate_sigmas * sigma_px * rad_per_px /
  // goal_distance_threshold_mm (0: no widening); Widening is max(1, this * range).
  std::vector<double> widening_per_mm_;
  void UpdateWidening();
  int num_cameras_ = 0;

  // Per Compute.
  std::span<const PredictedMarker> predicted_;
  std::vector<Det> dets_;
  std::vector<int> cam_begin_;     // dets_ of rig camera c: [cam_begin_[c], cam_begin_[c+1])
  std::vector<int> estimate_det_;  // [estimate * num_cameras + c] -> det or -1
  std::vector<std::pair<int64_t, int>> id_index_;  // sorted (marker id, predicted index)
  // The same as a table over ids [dense_first_id_, + size) when the ids are compact (the
  // usual case: ids are handed out in order and most of them live), -1 where none;
  // empty otherwise. A look-up per detection, where the binary search's unpredictable
  // branches cost more than the rest of preparing the detection.
  std::vector<int> dense_index_;
  int64_t dense_first_id_ = 0;
  // Index into predicted_ of a marker id, -1 if none.
  int EstimateOf(MarkerId id) const;
  Tree tree_;
  std::vector<Goal> goals_;
  std::vector<int> goal_dets_;
  std::vector<int> order_;
  std::vector<char> estimate_used_;
  std::vector<ObservationRef> members_swap_;
  std::vector<Eigen::Vector2d> xy_swap_;
};

}  // namespace ocelli
