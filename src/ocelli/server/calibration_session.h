// Calibrating the rig from the control app: board views are captured (every camera
// at once, one board pose per capture), their coverage of each image is kept, the
// calibration (Zhang's method per camera then the joint rig adjustment, or Tsai's per
// camera) runs on a worker thread, and the result (parameters, RMS, residuals) can be
// applied: written as the new rig file and served by GET /api/rig.
//
// Capture source: with a simulator scenario, a capture renders the board at the next
// pose of a view plan (close, tilted views per camera for the intrinsics; poses in the
// common volume seen by several cameras for the extrinsics), exactly what a careful
// user would show the cameras, and detects it as real images are detected. With live
// cameras, a capture grabs one full-resolution frame of every camera (the nodes send
// it on request, ControlMsg::grab) while the user holds the board still; `interval_ms`
// between captures gives them time to move it to the next pose.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ocelli/calib/rig_calibration.h"
#include "ocelli/camera/rig.h"
#include "ocelli/util/status.h"

namespace cv {
class Mat;
}

namespace ocelli {

// One frame of the live cameras for a capture: the images (8-bit grey, full size) of the
// cameras that sent one, all of the same frame.
struct GrabbedFrame {
  int64_t sequence = -1;
  std::vector<std::pair<CameraId, cv::Mat>> images;
};
// Blocks until the frame has come (or fails: no main, no camera answered in time).
using FrameGrabber = std::function<Result<GrabbedFrame>()>;

class CalibrationSession {
 public:
  // `rig`: the cameras to calibrate (their ids and sizes; with a scenario, also the
  // simulated truth the board is rendered through). `out_dir`: where "apply" writes.
  // Without a scenario, captures come from `grabber` (none: no capture).
  CalibrationSession(const Rig& rig, const std::string& scenario, const std::string& out_dir = "",
                     FrameGrabber grabber = nullptr);
  ~CalibrationSession();

  nlohmann::json ToJson();
  // capture {"count": n, "interval_ms": t (live), "board": {...} (before the first)},
  // run {"method": "zhang"|"tsai"}, apply, reset.
  Result<nlohmann::json> Action(const std::string& action, const nlohmann::json& body);
  // The applied rig, if any (what the page then shows as the rig).
  std::optional<Rig> applied_rig();
  // The result of the last calibration run, applied or not.
  std::optional<Rig> calibrated_rig();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ocelli
