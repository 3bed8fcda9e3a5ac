// What the live stream says about one frame set, and its three encodings: protobuf
// (proto/stream.proto), JSON (the same fields, docs/stream.md) and OSC (one bundle of
// /ocelli/frame, /ocelli/marker and /ocelli/body messages).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/scene/tracked_set.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct StreamFrameData {
  int64_t frame = 0;
  double time_s = 0;
  int64_t exposure_ns = 0;  // earliest exposure stamp of the frame set's cameras
  int cameras = 0;
  int cameras_missing = 0;
  TrackedSet tracked;
  // Filled by LiveStream::Publish: when the tracker handed the frame set over.
  int64_t sent_unix_ns = 0;
  int64_t sent_monotonic_ns = 0;
  uint64_t dropped_before = 0;
};

std::string EncodeStreamProtobuf(const StreamFrameData& frame);
std::string EncodeStreamJson(const StreamFrameData& frame);
// The receiving side (what `ocelli stream listen` and the tests read); a message that is
// not a stream frame is an error saying why. Marker covariances come back as the
// position_sd_mm on the diagonal.
Result<StreamFrameData> DecodeStreamProtobuf(const void* data, size_t size);
Result<StreamFrameData> DecodeStreamJson(const std::string& text);

// One OSC message, before it is packed: its address and typed arguments (OSC types
// 'i' int32, 'f' float32, 's' string).
struct OscArg {
  char type = 'i';
  int32_t i = 0;
  float f = 0;
  std::string s;
};
struct OscMessage {
  std::string address;
  std::vector<OscArg> args;
};
// The frame set as OSC messages: /ocelli/frame (frame, time_s, markers, bodies), then one
// /ocelli/marker (id, x_mm, y_mm, z_mm, predicted) per marker and one /ocelli/body (name,
// x_mm, y_mm, z_mm, qw, qx, qy, qz, rmse_mm, n_markers, predicted) per body. OSC has
// 32-bit numbers only: the frame number wraps at 2^31.
std::vector<OscMessage> StreamOscMessages(const StreamFrameData& frame);

}  // namespace ocelli
