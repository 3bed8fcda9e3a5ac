// What a camera node sends to the main for one trigger: the 2-D observations of one
// camera, each carrying the id of its 2-D track and, where the main has told it (or
// the main's own bookkeeping knows), the 3-D marker it belongs to.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "ocelli/util/ids.h"

namespace ocelli {

struct Observation2d {
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();  // projected sphere centre, distorted pixels
  double radius_px = 0;
  double score = 0;
  Track2dId track_id;  // the 2-D track (per camera) this detection was assigned to
  MarkerId marker_id;  // the 3-D marker of that track, if known (invalid otherwise)
};

struct CameraObservations {
  CameraId camera_id;
  int64_t sequence = 0;      // trigger sequence number: frame index of the frame set
  int64_t timestamp_ns = 0;  // exposure time stamp
  double exposure_us = 0;
  std::vector<Observation2d> observations;
};

// All cameras of one trigger. A camera missing from `cameras` (late, lost) sees nothing.
struct FrameSet {
  int64_t sequence = 0;
  double time_s = 0;
  std::vector<CameraObservations> cameras;
};

}  // namespace ocelli
