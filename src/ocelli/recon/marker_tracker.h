// 3-D marker tracks: the main side of Bamrungthai & Sangveraphunsiri, sections 5-6 for one frame
// set,
//
//   annotate -> correspond -> reconstruct -> update tracks
//
//   1. annotate: the 2-D observations get the MarkerId their 2-D track had last frame
//      (the tracker keeps, per camera, Track2dId -> MarkerId, learned from the groups),
//      so the estimated objects of the correspondence search find "the detection whose
//      2-D track carries its ID" without the camera nodes knowing anything of 3-D;
//   2. correspond (recon/correspondence.h) with the tracks' constant-acceleration
//      predictions as the estimated objects;
//   3. reconstruct (recon/reconstructor.h): DLT + LM + covariance, outliers dropped;
//   4. update: a reconstructed marker updates its track's filter
//      (track/motion_model.h, ConstantAccelerationFilter3d); a new marker near the
//      prediction of a track that was not seen takes that track's id (a marker that
//      comes back after being hidden, or whose 2-D tracks restarted), else it gets a new
//      MarkerId; a track not seen coasts on its prediction for max_coast_s seconds, then
//      ends. The filter's measurement noise is each point's triangulation covariance,
//      and the detection noise the covariance comes from (reconstruction.triangulation
//      .sigma_px) also widens the correspondence's ray agreement (recon/correspondence.h).
//
// Deterministic: the same frame sets in give the same markers out, bit for bit. The
// steady state (the same markers frame after frame) allocates nothing in the
// pointer form of Process.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/recon/correspondence.h"
#include "ocelli/recon/reconstructor.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/scene/marker3d.h"
#include "ocelli/track/motion_model.h"

namespace ocelli {

struct MarkerTrackerOptions {
  CorrespondenceOptions correspondence;
  ReconstructorOptions reconstruction;
  ConstantAccelerationOptions motion = ConstantAccelerationOptions::ForMillimetres();
  // A track not reconstructed keeps its id this long, then ends, s. 1 s: a marker hidden
  // by a passing arm or a turning body comes back under its id.
  double max_coast_s = 1.0;
  // A new track is output from its confirm_frames-th consecutive frame set on; a track
  // not yet confirmed ends at its first miss. 1: at once. 2 removes almost all ghosts
  // (false detections that happen to meet in 3 cameras) at one frame set of delay.
  int confirm_frames = 1;
  // Output coasting tracks (predicted = true, position = prediction, n_cameras = 0).
  bool output_coasting = false;
  // A new marker takes the id of an unseen track when it is within
  //   min(max(reacquire_distance_mm, reacquire_sigmas * sigma, turn_gate_factor * |v| dt),
  //       max_reacquire_distance_mm)
  // of the track's prediction (nearest pairs first); sigma: the standard deviation per
  // axis of the predicted position and the new point (the filter's covariance, wider
  // the longer the track coasts), |v| dt: the distance the track moves at its speed
  // since it was last seen (2: every point reachable by reversing, a bounce).
  double reacquire_distance_mm = 20.0;
  double reacquire_sigmas = 4.0;
  double turn_gate_factor = 2.0;
  double max_reacquire_distance_mm = 1000.0;
  // A 2-D track -> marker entry not confirmed for this many frame sets is forgotten.
  int id_map_ttl_frames = 60;
  // Estimate the detection noise online from the reconstructed points' reprojection
  // residuals (a point seen by n cameras has E[sum of squared residuals] = sigma^2 (2n - 3))
  // and use it where it exceeds reconstruction.triangulation.sigma_px, which is then the
  // least noise assumed: far cameras and blurred blobs widen every gate by themselves.
  // A frame set whose estimate grew by a third or more is matched and triangulated again.
  bool estimate_noise = true;
  // The estimate forgets with a horizon of this many points.
  int noise_window_points = 500;
  std::string Validate() const;
  bool operator==(const MarkerTrackerOptions&) const = default;
};

// Wall time of the steps of the last Process, microseconds.
struct MarkerTrackerTiming {
  double annotate_us = 0;
  double correspond_us = 0;
  double reconstruct_us = 0;
  double update_us = 0;  // filters, ids, output
};

class MarkerTracker3d {
 public:
  // Keeps a reference to the rig: it must outlive the tracker. Throws CheckError on
  // invalid options (the message names the field).
  MarkerTracker3d(const Rig& rig, const MarkerTrackerOptions& options);

  // One frame set; returns its markers ordered by id. frame_set.time_s must not go back.
  std::vector<Marker3d> Process(FrameSet frame_set);
  // The same, annotating *frame_set in place and writing into *markers (buffers reused:
  // no allocation in the steady state).
  void Process(FrameSet* frame_set, std::vector<Marker3d>* markers);

  // Sets Observation2d::marker_id from the learned Track2dId -> MarkerId map of each
  // camera (observations without a known 2-D track are left as they are).
  void AnnotateMarkerIds(FrameSet* frame_set) const;

  // The last frame set's intermediate results (for metrics and tests).
  const CorrespondenceResult& last_correspondence() const { return correspondence_result_; }
  const ReconstructionResult& last_reconstruction() const { return reconstruction_result_; }
  const MarkerTrackerTiming& last_timing() const { return timing_; }
  int num_tracks() const { return static_cast<int>(tracks_.size()); }
  // Ids handed out so far (the next new marker gets this one).
  int64_t next_marker_id() const { return next_id_; }
  const MarkerTrackerOptions& options() const { return options_; }
  // The detection noise the gates use now, px: the configured least or the estimate.
  double noise_sigma_px() const { return sigma_px_; }
  // The online estimate alone (0 before enough points).
  double estimated_noise_sigma_px() const { return estimated_sigma_px_; }

 private:
  struct Track {
    MarkerId id;
    ConstantAccelerationFilter3d filter;
    int missed = 0;  // consecutive frame sets not reconstructed
    double last_seen_s = 0;
    int seen = 1;     // frame sets reconstructed
    int marker = -1;  // this frame set: index into the reconstruction's markers, or -1
  };
  struct IdEntry {
    MarkerId marker;
    int64_t last_frame = 0;
  };
  int TrackIndex(MarkerId id) const;
  double PointVariance(const Marker3d& m) const;  // binary search; tracks_ are ordered by id
  void LearnIds(const FrameSet& frame_set);
  void ForgetIds();
  // Drops the id-map entries of the markers in `ended` (sorted).
  void ForgetEndedMarkers(const std::vector<MarkerId>& ended);
  // Forgetting sums of squared residuals (px^2) and of their degrees of freedom.
  struct NoiseSums {
    double sum_sq_px2 = 0;
    double dof = 0;
  };
  // The noise estimate becomes `before` with the last reconstruction's residuals added
  // (so a frame set matched again counts once); returns the noise the gates should use.
  double UpdateNoiseEstimate(const NoiseSums& before);
  void UseNoise(double sigma_px);

  const Rig& rig_;
  MarkerTrackerOptions options_;
  MultiViewCorrespondence correspondence_;
  Reconstructor reconstructor_;
  std::vector<Track> tracks_;
  int64_t next_id_ = 0;
  int64_t frames_ = 0;
  double sigma_px_ = 0;            // the noise the gates use
  double estimated_sigma_px_ = 0;  // the online estimate
  NoiseSums noise_;                // behind estimated_sigma_px_
  double last_time_s_ = -std::numeric_limits<double>::infinity();
  // Per rig camera: Track2dId value -> marker. Every entry names a live track (ended
  // tracks' entries go when they end), so annotating a frame set is one look-up per
  // observation.
  std::vector<std::unordered_map<int64_t, IdEntry>> id_maps_;

  // Per frame-set buffers.
  std::vector<PredictedMarker> predicted_;
  CorrespondenceResult correspondence_result_;
  ReconstructionResult reconstruction_result_;
  std::vector<int> new_markers_;
  std::vector<MarkerId> ended_;
  std::vector<std::pair<double, std::pair<int, int>>> reacquire_pairs_;
  MarkerTrackerTiming timing_;
};

}  // namespace ocelli
