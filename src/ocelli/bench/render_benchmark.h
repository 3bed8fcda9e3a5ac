// Rendering speed, measured in the library so `ocelli bench render` stays thin.
#pragma once

#include <cstdint>

namespace ocelli {

struct RenderBenchmarkOptions {
  double seconds = 2.0;  // time budget per measured item
  bool quick = false;    // a few frames only (smoke tests)
  uint64_t seed = 1;
};

struct RenderBenchmarkResult {
  // 640x480, one camera of the papers' rig, the three spheres of paper-circle-xy-3
  // moving frame to frame, 4x4 supersamples, retro-reflective.
  double render_frames_per_s = 0;        // noise-free
  double render_noisy_frames_per_s = 0;  // with Gaussian noise (sigma 1)
  double render_blur_frames_per_s = 0;   // fast-3: 400 fps motion, 2 ms exposure, noise
  double board_frames_per_s = 0;         // the chessboard filling ~1/6 of the image
  // Same-run baseline: allocating and clearing a 640x480 8-bit image.
  double memset_frames_per_s = 0;
  double ray_table_build_ms = 0;  // once per lens (cached), for the papers' camera
  double sphere_radius_px = 0;    // the spheres' image radius in the measured frames
};

RenderBenchmarkResult RunRenderBenchmark(const RenderBenchmarkOptions& options);

}  // namespace ocelli
