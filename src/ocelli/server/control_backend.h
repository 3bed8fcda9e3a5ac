// What the control app's server asks of the system it controls. The server (HTTP,
// WebSocket, tokens, per-client queues) knows nothing of the cluster; a backend
// (main_backend.h over the cluster's Main, or a fake in the tests) answers in JSON.
//
// Every method may be called from the server's I/O thread at any time and must return
// promptly: long work (a calibration) runs elsewhere and is polled. Errors are Status
// values, which the server turns into HTTP codes: InvalidArgument 400, NotFound 404,
// Unavailable 409, Degenerate 422, IoError and Internal 500.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

// A file to send as a download.
struct DownloadFile {
  std::string path;          // on disk
  std::string content_type;  // e.g. text/csv
  std::string filename;      // what the browser saves it as
};

// An encoded image (a camera's thumbnail).
struct ImageBytes {
  std::string content_type;  // image/jpeg or image/png
  std::string data;
  int64_t sequence = -1;  // the frame it shows
};

class ControlBackend {
 public:
  virtual ~ControlBackend() = default;

  // The system's state (run, nodes, cameras, rates, latencies, recording).
  virtual nlohmann::json StatusJson() = 0;
  // The rig: cameras with size, model, pose and the world rays of the image corners.
  virtual nlohmann::json RigJson() = 0;
  // The detection and tracking parameters in force, with each node's acknowledgement.
  virtual nlohmann::json ParametersJson() = 0;
  // {"name": value, ...}: validated as a whole, then sent to every node.
  virtual Result<nlohmann::json> SetParameters(const nlohmann::json& values) = 0;
  // One camera's acquisition: {"exposure_us", "gain_db", "frame_rate_hz"} (any subset).
  virtual Result<nlohmann::json> SetCameraSettings(int64_t camera,
                                                   const nlohmann::json& settings) = 0;
  // "stop": ends the run (the main finishes as on Ctrl-C).
  virtual Result<nlohmann::json> RunAction(const std::string& action) = 0;

  virtual Result<nlohmann::json> StartRecording(const std::string& name) = 0;
  virtual Result<nlohmann::json> StopRecording() = 0;
  virtual nlohmann::json RecordingsJson() = 0;
  // format: csv, trc or c3d.
  virtual Result<DownloadFile> RecordingFile(const std::string& name,
                                             const std::string& format) = 0;

  virtual Result<ImageBytes> Thumbnail(int64_t camera) = 0;
  // The newest thumbnail (as a data URL) with the detections and marker IDs of its frame.
  virtual Result<nlohmann::json> CameraView(int64_t camera) = 0;

  // Calibration: the state (method, views captured, coverage, result) and its actions
  // ("capture", "run", "apply", "reset"; `body` carries their arguments).
  virtual nlohmann::json CalibrationJson() = 0;
  virtual Result<nlohmann::json> CalibrationAction(const std::string& action,
                                                   const nlohmann::json& body) = 0;
};

}  // namespace ocelli
