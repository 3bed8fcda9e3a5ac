// Rigid bodies tracked in 6-DoF, one frame set at a time, after the 3-D markers:
//
//   identify (bodies/body_identifier.h): each body's design markers among the frame
//       set's 3-D points, trying first the 3-D track ids the body took last frame set
//       (so a tracked body costs a few lookups and two bodies cannot swap);
//   pose: Kabsch/Umeyama without scale (Eigen::umeyama) on the matched points, then
//       Gauss-Newton on the reprojection error of the markers' 2-D observations in
//       every camera (each observation of a matched marker, sigma_px each); the
//       covariance is sigma_px^2 (J^T J)^-1 at the optimum (from the points' 3-D
//       covariances when too few 2-D observations constrain the pose);
//   predict: a body not found is carried at constant linear and angular velocity for
//       max_predict_s seconds (predicted = true, n_markers = 0), then dropped until found
//       (searched for every search_interval_s).
//
// Pose perturbation (the covariance's order, scene/body_pose.h): world_from_body =
// (exp([dtheta]) R, t + dt), i.e. a small rotation dtheta (rad, world axes, about the
// body origin) and a translation dt (mm, world).
//
// Marker ids: a body's markers are renamed so tracks.csv keeps one id per physical body
// marker: marker k of the body at index b of the definitions gets
//   marker_id_base + b * marker_ids_per_body + k     (1000000 + 1000 b + k by default),
// far above the 3-D tracker's own ids (counting from 0). A marker not matched in a frame
// set keeps the tracker's id there.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ocelli/bodies/body_definition.h"
#include "ocelli/bodies/body_identifier.h"
#include "ocelli/camera/rig.h"
#include "ocelli/recon/triangulate.h"
#include "ocelli/scene/body_pose.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/scene/marker3d.h"

namespace ocelli {

struct BodyTrackerOptions {
  BodyIdentifierOptions identify;
  // Refine the pose on the 2-D observations (else the Kabsch pose of the 3-D points).
  bool refine_2d = true;
  // The 2-D detection noise, px (recon's TriangulationOptions::sigma_px).
  double sigma_px = 0.3;
  // Gauss-Newton steps from the Kabsch pose (0: none; the covariance then comes from the
  // 3-D points).
  int max_refine_iterations = 1;
  // An observation farther than this from the projection of its marker at the Kabsch
  // pose is not used (a merged or mistaken detection), px.
  double max_observation_error_px = 3.0;
  // A body not found is predicted this long, s.
  double max_predict_s = 0.25;
  // A body lost for longer (or not seen yet) is searched for at most this often, s (0:
  // every frame set). A tracked body whose prior fails is searched for at once.
  double search_interval_s = 0.1;
  // Rename the matched markers with the bodies' ids (scheme above).
  bool rename_markers = true;
  int64_t marker_id_base = 1'000'000;
  int64_t marker_ids_per_body = 1000;
  std::string Validate() const;
  bool operator==(const BodyTrackerOptions&) const = default;
};

struct BodyTrackerTiming {
  double identify_us = 0;
  double pose_us = 0;  // Kabsch + 2-D refinement + covariance
};

class BodyTracker {
 public:
  // Throws CheckError on invalid options or a body set CheckBodySet refuses.
  BodyTracker(const Rig& rig, const std::vector<BodyDefinition>& bodies,
              const BodyTrackerOptions& options);

  // One frame set: `markers` its 3-D markers (renamed in place, see above), `frame_set`
  // its 2-D observations with marker_id = the 3-D marker each was triangulated into
  // this frame set (invalid otherwise; then only the 3-D points are used).
  // Returns one pose per body found or predicted, in definition order.
  const std::vector<BodyPose>& Process(const FrameSet& frame_set, double time_s,
                                       std::vector<Marker3d>* markers);

  // Forgets every body's last pose and ids: the next frame set identifies from scratch.
  void Reset() { states_.assign(bodies_.size(), State()); }

  MarkerId BodyMarkerId(int body, int marker) const {
    return MarkerId(options_.marker_id_base + body * options_.marker_ids_per_body + marker);
  }
  const std::vector<BodyDefinition>& bodies() const { return bodies_; }
  const std::vector<BodyPose>& last_poses() const { return poses_; }
  const BodyTrackerTiming& last_timing() const { return timing_; }
  const BodyTrackerOptions& options() const { return options_; }

 private:
  struct State {
    bool tracked = false;  // has a pose to predict from
    double last_seen_s = 0;
    double last_search_s = -std::numeric_limits<double>::infinity();  // untracked: last search
    Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
    Eigen::Vector3d velocity_mm_per_s = Eigen::Vector3d::Zero();
    Eigen::Vector3d angular_rad_per_s = Eigen::Vector3d::Zero();
    std::vector<MarkerId> track_ids;  // the 3-D tracker's ids the body took last
  };
  struct Obs {
    int point;   // index into the frame set's markers
    int camera;  // rig index
    Eigen::Vector2d uv;
  };
  void EstimatePose(int body, const BodyMatch& match, const std::vector<Marker3d>& markers,
                    BodyPose* pose);

  Rig rig_;
  std::vector<CameraProjector> projectors_;
  std::vector<BodyDefinition> bodies_;
  BodyTrackerOptions options_;
  BodyIdentifier identifier_;
  std::vector<State> states_;
  std::vector<BodyPose> poses_;
  BodyTrackerTiming timing_;
  // Per frame set scratch.
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> sd_;
  std::vector<std::pair<int64_t, int>> point_of_id_;  // (tracker id, point), sorted
  std::vector<Obs> obs_;         // of the points the bodies took, grouped by point
  std::vector<int> obs_start_;   // per point: its first observation in obs_ (size np + 1)
  std::vector<Obs> obs_sorted_;  // scratch of the grouping
  std::vector<int> fill_;
  std::vector<char> used_;
  std::vector<int> prior_;
  std::vector<std::pair<int, int>> uses_;  // (design marker, index into obs_)
  std::vector<BodyMatch> matches_;
  std::vector<char> found_;
};

}  // namespace ocelli
