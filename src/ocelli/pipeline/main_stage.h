// The main-side stage (Bamrungthai & Sangveraphunsiri, "3-D reconstruction module"): a frame set of
// 2-D observations from all cameras -> multi-view correspondence -> triangulation -> 3-D tracks
// with stable IDs. The cluster's main runs it on assembled frame sets; the single-process tracker
// runs it in-line: same input, same output.
#pragma once

#include <memory>
#include <vector>

#include "ocelli/bodies/body_definition.h"
#include "ocelli/bodies/body_tracker.h"
#include "ocelli/camera/rig.h"
#include "ocelli/recon/marker_tracker.h"
#include "ocelli/scene/body_pose.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/scene/marker3d.h"

namespace ocelli {

struct MainStageOptions {
  // Correspondence (the papers' best-first search or its fast form), reconstruction
  // (DLT + LM, outlier rejection) and 3-D tracks (prediction, coasting, re-acquisition).
  MarkerTrackerOptions tracker;
  // Rigid bodies tracked after the markers (bodies/body_tracker.h); none: markers only.
  // body_tracker.sigma_px is replaced by tracker.reconstruction.triangulation.sigma_px.
  std::vector<BodyDefinition> bodies;
  BodyTrackerOptions body_tracker;
  std::string Validate() const;
  bool operator==(const MainStageOptions&) const = default;
};

class MainStage {
 public:
  MainStage(const Rig& rig, const MainStageOptions& options);
  ~MainStage();
  MainStage(MainStage&&) noexcept;
  MainStage& operator=(MainStage&&) noexcept;

  // Cameras missing from the frame set count as "not visible". With bodies, the markers
  // a body took carry the body's marker ids (bodies/body_tracker.h).
  std::vector<Marker3d> Process(const FrameSet& frame_set);
  // The bodies of the last Process (found or predicted, in definition order).
  const std::vector<BodyPose>& last_bodies() const;
  const Rig& rig() const;
  // The detection noise the gates use now (the configured least or the online estimate).
  double noise_sigma_px() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ocelli
