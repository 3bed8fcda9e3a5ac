#include "ocelli/capture/sim_source.h"

#include <cmath>

namespace ocelli {

Result<std::unique_ptr<SimSource>> SimSource::Create(std::shared_ptr<const Scenario> scenario,
                                                     const std::vector<CameraId>& cameras,
                                                     uint64_t seed) {
  if (scenario->SimulatesDetections()) {
    return Status::InvalidArgument(
        "scenario '" + scenario->name +
        "' simulates detections, not images (detections.noise_px): run it with "
        "`ocelli track --source sim:...`, which takes detections");
  }
  std::unique_ptr<SimSource> src(new SimSource());
  src->scenario_ = std::move(scenario);
  src->seed_ = seed;
  const Rig& rig = src->scenario_->rig;
  if (cameras.empty()) {
    for (size_t i = 0; i < rig.cameras.size(); ++i) src->camera_indices_.push_back(int(i));
  } else {
    for (CameraId id : cameras) {
      const int i = rig.IndexOf(id);
      if (i < 0) {
        return Status::NotFound("scenario '" + src->scenario_->name + "' has no camera " +
                                std::to_string(id.value));
      }
      src->camera_indices_.push_back(i);
    }
  }
  return src;
}

std::vector<CameraId> SimSource::cameras() const {
  std::vector<CameraId> ids;
  for (int i : camera_indices_) ids.push_back(scenario_->rig.cameras[i].camera_id);
  return ids;
}

std::vector<CapturedFrame> SimSource::Capture(int64_t sequence) {
  std::vector<CapturedFrame> out;
  out.reserve(camera_indices_.size());
  const double t = scenario_->FrameTime(static_cast<int>(sequence));
  for (int i : camera_indices_) {
    CapturedFrame f;
    f.camera_id = scenario_->rig.cameras[i].camera_id;
    f.sequence = sequence;
    f.time_s = t;
    f.timestamp_ns = static_cast<int64_t>(std::llround(t * 1e9));
    f.exposure_us = scenario_->render.exposure_s * 1e6;
    if (sequence < 0 || sequence >= scenario_->NumFrames()) {
      f.status = Status::NotFound("sim: frame " + std::to_string(sequence) + " is past the end");
    } else {
      f.image = scenario_->RenderCamera(static_cast<int>(sequence), i, seed_);
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace ocelli
