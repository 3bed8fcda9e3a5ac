// `ocelli bench render`: simulator rendering speed (frames/s) with a same-run baseline.
#include "ocelli/bench/render_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"  // OCELLI_CONCAT

namespace ocelli {
namespace {

nlohmann::json RunRender(const BenchContext& ctx) {
  RenderBenchmarkOptions o;
  o.seconds = ctx.seconds;
  o.quick = ctx.quick;
  o.seed = ctx.seed;
  const RenderBenchmarkResult r = RunRenderBenchmark(o);
  return {{"image_width_px", 640},
          {"image_height_px", 480},
          {"spheres", 3},
          {"sphere_radius_px", r.sphere_radius_px},
          {"supersamples_per_axis", 4},
          {"render_frames_per_s", r.render_frames_per_s},
          {"render_noisy_frames_per_s", r.render_noisy_frames_per_s},
          {"render_blur_frames_per_s", r.render_blur_frames_per_s},
          {"board_frames_per_s", r.board_frames_per_s},
          {"memset_frames_per_s", r.memset_frames_per_s},
          {"ray_table_build_ms", r.ray_table_build_ms}};
}

OCELLI_REGISTER_BENCH("render",
                      "simulator: 640x480 frames/s (3 spheres, 1 camera) vs clearing the image",
                      RunRender);

}  // namespace
}  // namespace ocelli
