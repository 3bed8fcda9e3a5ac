// Frame sources: where a camera node's images come from. A source owns one or more
// cameras and captures all of them on one trigger (the papers' software trigger to a
// primary camera, the others following), so frames of one trigger share `sequence`.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ocelli/util/ids.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct CapturedFrame {
  CameraId camera_id;
  int64_t sequence = 0;      // trigger sequence number
  double time_s = 0;         // scene time of the exposure (simulated or from the device)
  int64_t timestamp_ns = 0;  // exposure time stamp (device clock or wall clock)
  double exposure_us = 0;
  cv::Mat image;  // 8-bit grey, the camera's size
  Status status;  // not ok: this camera has no frame for this trigger
};

// A change of one camera's acquisition settings (a control app's request); an absent
// value leaves that setting as it is.
struct CameraSettingsChange {
  CameraId camera_id;
  std::optional<double> exposure_us;
  std::optional<double> gain_db;
  std::optional<double> frame_rate_hz;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual std::vector<CameraId> cameras() const = 0;
  // Number of frames the source can give, or -1 if unbounded (live cameras).
  virtual int64_t num_frames() const = 0;
  // Triggers and captures frame `sequence` on every camera of the source. One entry per
  // camera; a camera that failed carries a non-ok status (the run goes on without it).
  virtual std::vector<CapturedFrame> Capture(int64_t sequence) = 0;
  virtual std::string description() const = 0;
  // What a source does once before its first capture (tables, buffers, a camera's first
  // slow frame), so that the first triggered frames are on time. A node calls it before
  // it registers with the main.
  virtual void Prepare() {}
  // Applies settings between captures (called from the capturing thread). Sources
  // without settings (files, the simulator) refuse, naming themselves.
  virtual Status ApplySettings(const CameraSettingsChange& change) {
    return Status::InvalidArgument(description() + ": camera " +
                                   std::to_string(change.camera_id.value) +
                                   " has no acquisition settings to change");
  }
};

}  // namespace ocelli
