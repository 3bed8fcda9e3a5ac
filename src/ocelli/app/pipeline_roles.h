// The pipeline's stages in the cluster's roles: a node runs a FrameSource and one
// CameraStage per camera (PipelineNodeCameras); the main runs the MainStage
// (MakeMainStageProcessor). These are the same stages the single-process tracker
// (pipeline/tracker.h) runs, fed the same way, so both give the same tracks.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ocelli/capture/frame_source.h"
#include "ocelli/cluster/main_node.h"
#include "ocelli/cluster/node.h"
#include "ocelli/pipeline/camera_stage.h"
#include "ocelli/pipeline/main_stage.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/log_limiter.h"

namespace ocelli {

class PipelineNodeCameras : public NodeCameras {
 public:
  // `rig` holds (at least) the source's cameras.
  PipelineNodeCameras(std::unique_ptr<FrameSource> source, const Rig& rig,
                      const CameraStageOptions& options);
  std::vector<CameraInfo> cameras() const override { return info_; }
  int64_t num_frames() const override { return source_->num_frames(); }
  Output Process(int64_t sequence, double time_s, bool want_images) override;
  void Prepare() override { source_->Prepare(); }
  // Parameters: camera_stage.detector (fast | hough), camera_stage.min_radius_px,
  // camera_stage.max_radius_px, camera_stage.sphere_radius_mm, camera_stage.threshold
  // (auto | adaptive | fixed), camera_stage.fixed_threshold (grey level), for every
  // camera of the node; the 2-D tracks go on. Camera settings go to the source.
  std::vector<std::string> ApplyControl(const std::map<std::string, std::string>& parameters,
                                        const std::vector<CameraSettings>& settings) override;

 private:
  std::unique_ptr<FrameSource> source_;
  std::vector<CameraInfo> info_;
  std::vector<CameraStage> stages_;  // in source camera order
  LogLimiter bad_frame_log_;         // frames of the wrong size: once, then a while
};

// Precomputes every frame of another NodeCameras once and replays the observations:
// lets a benchmark drive the main at full rate without the nodes' rendering cost.
// `loop`: trigger k gets frame k mod `frames`, stamped with k's sequence and time, with
// no end (a soak runs for hours on a few seconds of rendering; the markers jump back at
// every lap, as a tracker must also survive).
class ReplayNodeCameras : public NodeCameras {
 public:
  ReplayNodeCameras(NodeCameras& inner, int64_t frames, bool loop = false);
  std::vector<CameraInfo> cameras() const override { return info_; }
  int64_t num_frames() const override { return loop_ ? -1 : static_cast<int64_t>(frames_.size()); }
  Output Process(int64_t sequence, double time_s, bool want_images) override;

 private:
  std::vector<CameraInfo> info_;
  std::vector<std::vector<ObservationsMsg>> frames_;
  bool loop_ = false;
};

// The main-side stage as the main's processor. Frame sets are put in rig order first,
// as the single-process tracker builds them.
FrameSetProcessor MakeMainStageProcessor(const Rig& rig, const MainStageOptions& options);

// A simulator scenario and the camera-stage options that go with it (the sphere radius
// of its markers for the sphere-centre correction, as `ocelli track` does).
struct SimSetup {
  std::shared_ptr<const Scenario> scenario;
  CameraStageOptions camera;
};
Result<SimSetup> LoadSimSetup(const std::string& scenario_spec, const CameraStageOptions& base,
                              double sphere_radius_mm = -1);

// A short fingerprint of a rig's calibration (FNV-1a over ids, models, sizes, parameters,
// poses), so the main can refuse nodes set up with another rig.
std::string RigHash(const Rig& rig);

}  // namespace ocelli
