// Bounds on the numbers users give (files, flags, network), far beyond any real use and
// small enough that no single value can make a run allocate or loop without end. A value
// beyond one is a named error (exit 2), never an internal check.
#pragma once

#include <cstdint>

namespace ocelli {

// Frame numbers and frame counts: a day at 115 frames/s. One detection row at frame 1e9
// would otherwise have the tracker walk a billion empty frames.
inline constexpr int64_t kMaxFrames = 10'000'000;
// Cameras in a rig (the triangulation's camera masks are 64 bits).
inline constexpr int kMaxCameras = 64;
// Image width and height, pixels (beyond the largest machine-vision sensors; a 40000 x
// 40000 rig would have every stage allocate gigabytes per frame).
inline constexpr int kMaxImageSide = 16384;
// Detections of one image given in a file (the detectors keep at most 512).
inline constexpr int kMaxDetectionsPerImage = 10'000;

}  // namespace ocelli
