// The built-in simulator as a frame source: renders a scenario's frames on demand for a
// subset of its cameras (a node renders only the cameras it owns; images are
// deterministic in (seed, frame, camera), so nodes and a single process agree).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ocelli/capture/frame_source.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {

class SimSource : public FrameSource {
 public:
  // cameras: ids of the scenario's rig to render; empty = all.
  static Result<std::unique_ptr<SimSource>> Create(std::shared_ptr<const Scenario> scenario,
                                                   const std::vector<CameraId>& cameras,
                                                   uint64_t seed);

  std::vector<CameraId> cameras() const override;
  int64_t num_frames() const override { return scenario_->NumFrames(); }
  std::vector<CapturedFrame> Capture(int64_t sequence) override;
  std::string description() const override { return "sim:" + scenario_->name; }
  // Renders frame 0 once: builds each camera's ray table (0.1-0.2 s per lens).
  void Prepare() override { Capture(0); }
  const Scenario& scenario() const { return *scenario_; }

 private:
  SimSource() = default;
  std::shared_ptr<const Scenario> scenario_;
  std::vector<int> camera_indices_;  // into scenario_->rig.cameras
  uint64_t seed_ = 0;
};

}  // namespace ocelli
