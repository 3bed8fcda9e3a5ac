// Per-camera 2-D tracking (Bamrungthai & Sangveraphunsiri, section 5, figure 5): every track
// predicts its sphere's image position with a constant-acceleration filter (the "estimated
// object"), the detections of a frame are associated with these predictions
// (association.h: the exact A* variant by default, the papers' search selectable),
// associated tracks are corrected, the others coast, unassociated detections start new
// tracks, and a track that has missed more than max_coast_frames frames in a row is
// deleted. Track ids are never reused within one Tracker2d.
//
// The 3-D stage (the papers' 3-D search needs to know which 2-D track belongs to which
// marker) writes its decision back with SetMarkerId; every later observation of that
// track carries the marker id.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/scene/detection.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/track/association.h"
#include "ocelli/track/motion_model.h"
#include "ocelli/util/ids.h"

namespace ocelli {

struct Tracker2dOptions {
  // Motion model in pixels and seconds (see ConstantAccelerationOptions).
  ConstantAccelerationOptions motion;
  // Reward constant C, gate d_max (px), papers' max_goals, node budget.
  AssociationOptions association;
  // kExact (optimal, default), kPapersSearch (as published) or kHungarian (optimal).
  AssociationMethod method = AssociationMethod::kExact;
  // k: a track that misses this many frames in a row still coasts (keeps its id and
  // is predicted); at one miss more it is deleted. Default 15: at 30 Hz a marker may be
  // hidden for 1/2 s (another sphere passing in front, a hand) and come back under its
  // id. On crossing-12 k = 5 / 10 / 15 / 20 gave 45 / 35 / 19 / 17 ID switches in
  // camera 0 (docs/tracking.md); longer coasting extrapolates too far to help more.
  int max_coast_frames = 15;
  // The gate of each track, in px: the largest of the association's d_max, gate_sigmas
  // standard deviations of its predicted measurement (the filter's covariance: wide for
  // a new track, narrow for a steady one; a coasting track keeps the one of its last
  // measured frame; a disc of radius k holds
  // 1 - exp(-k^2 / 2) of a 2-D Gaussian, 99.97 % for 4), and turn_gate_factor times the
  // distance it moves in the interval at its current speed (2: every position reachable
  // by reversing, as in a bounce). Distances are divided by gate / d_max, so a detection
  // on any track's gate weighs what one at d_max does; a track whose gate is d_max
  // associates exactly as with the fixed gate.
  double gate_sigmas = 4.0;
  double turn_gate_factor = 2.0;
  // Detections flagged `merged` (several touching spheres in one blob) are not used to
  // correct a track (its centre is between spheres) but still get a track id from the
  // association; they never start a new track. Default true.
  bool skip_merged_updates = true;

  // Empty when valid, else which field and why.
  std::string Validate() const;
  bool operator==(const Tracker2dOptions&) const = default;
};

// A snapshot of one track, for inspection and tests.
struct Track2dState {
  Track2dId id;
  MarkerId marker_id;  // set by the 3-D stage, invalid until then
  Eigen::Vector2d position_px = Eigen::Vector2d::Zero();  // filtered, at last_time_s
  Eigen::Vector2d velocity_px_per_s = Eigen::Vector2d::Zero();
  Eigen::Vector2d acceleration_px_per_s2 = Eigen::Vector2d::Zero();
  int hits = 0;                // frames with an associated detection (incl. the first)
  int consecutive_misses = 0;  // frames since the last associated detection
  int age_frames = 0;          // frames since the track started
  double last_time_s = 0;      // time of the filter state (last update or coast)
};

class Tracker2d {
 public:
  // Throws CheckError on invalid options.
  explicit Tracker2d(const Tracker2dOptions& options);

  // One frame at time_s (non-decreasing across calls; CheckError otherwise). Returns one
  // observation per detection, in the order of `detections`, with its track id and the
  // marker id of that track. The only detections without a track id are `merged` ones
  // that no track claimed (with skip_merged_updates).
  std::vector<Observation2d> Update(const std::vector<Detection>& detections, double time_s);

  // Ties a track to a 3-D marker (the 3-D stage's decision). False if the track does
  // not exist (deleted meanwhile). An invalid marker id clears the tie.
  bool SetMarkerId(Track2dId track, MarkerId marker);

  std::vector<Track2dState> tracks() const;
  const AssociationResult& last_association() const { return last_association_; }
  const Tracker2dOptions& options() const { return options_; }
  int64_t frames() const { return frames_; }

 private:
  struct Track {
    Track2dId id;
    MarkerId marker_id;
    ConstantAccelerationFilter<2> filter;
    int hits = 1;
    int consecutive_misses = 0;
    int age_frames = 1;
    double covariance_gate_px = 0;  // at the last frame it was associated
  };

  Tracker2dOptions options_;
  Associator associator_;
  std::vector<Track> tracks_;
  Eigen::MatrixXd distances_;
  AssociationResult last_association_;
  int64_t next_id_ = 0;
  int64_t frames_ = 0;
  double last_time_s_ = 0;
};

}  // namespace ocelli
