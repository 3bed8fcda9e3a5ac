// The single-process tracker: every camera's CameraStage and the MainStage in one
// process, the same stages the cluster runs on nodes and main. Frame sets go in, 3-D
// markers come out, with per-stage timings.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/capture/frame_source.h"
#include "ocelli/pipeline/camera_stage.h"
#include "ocelli/pipeline/main_stage.h"

namespace ocelli {

struct TrackerOptions {
  CameraStageOptions camera;
  MainStageOptions main;
  // Run the camera stages of one frame set on this many threads (1 = in-line).
  int camera_threads = 1;
  std::string Validate() const;
  bool operator==(const TrackerOptions&) const = default;
};

struct StageTimes {
  double camera_s = 0;  // detect + 2-D track, all cameras (wall time)
  double main_s = 0;    // correspondence + triangulation + 3-D tracks
};

class Tracker {
 public:
  Tracker(const Rig& rig, const TrackerOptions& options);
  ~Tracker();

  // One trigger's frames (one per camera; frames with a bad status count as not seen).
  std::vector<Marker3d> ProcessFrames(const std::vector<CapturedFrame>& frames, int64_t sequence,
                                      double time_s);
  // One trigger's detections per camera (the detections:FILE.csv source).
  std::vector<Marker3d> ProcessDetections(
      const std::vector<std::pair<CameraId, std::vector<Detection>>>& detections, int64_t sequence,
      double time_s);

  const StageTimes& last_times() const { return last_times_; }
  // The rigid bodies of the last frame set (TrackerOptions::main.bodies).
  const std::vector<BodyPose>& last_bodies() const { return main_stage_.last_bodies(); }
  // The detection noise the main stage's gates use now, px.
  double noise_sigma_px() const { return main_stage_.noise_sigma_px(); }
  const Rig& rig() const { return rig_; }

 private:
  Rig rig_;
  TrackerOptions options_;
  std::vector<CameraStage> camera_stages_;  // in rig order
  MainStage main_stage_;
  StageTimes last_times_;
  FrameSet frame_set_;  // reused: no allocation per frame set in the steady state
  class CameraWorkers;
  std::unique_ptr<CameraWorkers> workers_;  // camera_threads > 1
};

}  // namespace ocelli
