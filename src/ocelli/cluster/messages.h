// The cluster's messages as C++ types, and their wire form (proto/ocelli.proto, one
// serialised ocelli.wire.Envelope per ZeroMQ frame; docs/protocol.md).
//
// Decode() is the only way bytes from the network become C++ values. It rejects, with a
// Status that names the peer and what was wrong, everything a broken or hostile peer can
// send: oversized or truncated frames, garbage, another protocol version, a type that
// does not match the body, absurd counts (more than kMaxDetections detections, more
// than kMaxCamerasPerNode cameras), non-finite or negative numbers where they make no
// sense. A rejected message is never half-used.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "ocelli/scene/frame_set.h"
#include "ocelli/util/ids.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/status.h"

namespace ocelli {

constexpr uint32_t kProtocolVersion = 1;
constexpr size_t kMaxMessageBytes = 4u << 20;  // 4 MiB: anything bigger is refused unread
constexpr size_t kMaxDetections = kMaxDetectionsPerImage;  // per camera per trigger
constexpr size_t kMaxCamerasPerNode = kMaxCameras;
constexpr size_t kMaxThumbnailBytes = 2u << 20;
constexpr size_t kMaxParameters = 256;
constexpr int64_t kMainNodeId = 0;

enum class MessageType {
  kRegister = 1,
  kRegisterAck = 2,
  kHeartbeat = 3,
  kObservations = 4,
  kTrigger = 5,
  kControl = 6,
  kStatus = 7,
  kThumbnail = 8,
};
const char* MessageTypeName(MessageType type);

struct CameraInfo {
  CameraId camera_id;
  int width = 0;   // px
  int height = 0;  // px
};

struct RegisterMsg {
  std::vector<CameraInfo> cameras;
  std::string software_version;
  std::string calibration_hash;
};

struct RegisterAckMsg {
  bool accepted = false;
  std::string reason;
  uint32_t heartbeat_interval_ms = 0;
  uint32_t offline_after_ms = 0;
};

struct HeartbeatMsg {
  int64_t monotonic_ns = 0;
};

// Observations travel as the pipeline's CameraObservations plus the scene time.
struct ObservationsMsg {
  CameraObservations observations;
  double time_s = 0;
};

struct TriggerMsg {
  int64_t sequence = 0;
  double time_s = 0;
  int64_t trigger_wall_ns = 0;
  bool fire = false;  // only the primary camera's node fires; the others follow
};

// A main's request to change a camera's acquisition (applied by sources that have
// settings: live cameras). 0 exposure / frame rate and no gain leave that setting.
struct CameraSettings {
  CameraId camera_id;
  double exposure_us = 0;
  std::optional<double> gain_db;
  double frame_rate_hz = 0;
};

struct ControlMsg {
  enum class Command { kNone = 0, kStart = 1, kStop = 2, kReregister = 3, kShutdown = 4 };
  Command command = Command::kNone;
  std::map<std::string, std::string> parameters;
  std::vector<CameraSettings> camera_settings;
  int64_t start_wall_ns = 0;  // free-running: frame k is exposed at start + k * period
  int64_t period_ns = 0;
  // Send one full-resolution image of every camera, of the first frame with sequence >=
  // grab_from_sequence (board views for calibration).
  bool grab = false;
  int64_t grab_from_sequence = 0;
};

struct CameraStatusMsg {
  CameraId camera_id;
  double fps = 0;
  uint64_t frames = 0;
  uint64_t drops = 0;
  uint32_t queue_depth = 0;
  int64_t last_sequence = -1;
};

struct StatusMsg {
  double fps = 0;
  uint64_t drops = 0;
  uint32_t send_queue_depth = 0;
  uint32_t trigger_queue_depth = 0;
  std::vector<CameraStatusMsg> cameras;
  uint64_t controls_applied = 0;
  std::string control_refusal;  // of the last CONTROL, empty if all was applied
};

struct ThumbnailMsg {
  enum class Format { kJpeg = 1, kPng = 2 };
  CameraId camera_id;
  int64_t sequence = 0;
  Format format = Format::kJpeg;
  int width = 0;
  int height = 0;
  std::string data;              // the encoded image
  bool full_resolution = false;  // a grab: the camera's whole image, unscaled
};

using MessageBody = std::variant<RegisterMsg, RegisterAckMsg, HeartbeatMsg, ObservationsMsg,
                                 TriggerMsg, ControlMsg, StatusMsg, ThumbnailMsg>;

struct Message {
  NodeId node_id;         // sender (kMainNodeId for the main)
  uint64_t sequence = 0;  // per-sender counter
  int64_t sent_wall_ns = 0;
  MessageBody body;

  MessageType type() const;
};

// Serialises (always succeeds for values that pass Validate; checks otherwise).
std::string Encode(const Message& message);
// Parses and validates bytes from `peer` (a name for error messages: "node 3",
// "tcp://10.0.0.2:5555"). Errors read "<peer>: <what>", e.g. "node 3: observations:
// detection 17: u_px is not finite".
Result<Message> Decode(std::string_view bytes, std::string_view peer);
// The checks Decode applies to a body, for values built in C++ ("" if fine).
std::string Validate(const Message& message);

}  // namespace ocelli
