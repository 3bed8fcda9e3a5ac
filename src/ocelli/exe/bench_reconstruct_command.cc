// `ocelli bench reconstruct`: association + reconstruction + 3-D tracking alone (no
// images) over a sweep of studio sizes, markers x cameras from the papers' 3 x 4 to
// 200 x 32, and how the cost grows with them. The measuring code is
// bench/reconstruct_benchmark.h.
#include <cmath>

#include "ocelli/bench/reconstruct_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

nlohmann::json RunReconstructBench(const BenchContext& ctx) {
  struct Size {
    int markers, cameras;
  };
  const std::vector<Size> sizes = ctx.quick
                                      ? std::vector<Size>{{3, 4}, {20, 8}}
                                      : std::vector<Size>{{3, 4}, {25, 8}, {100, 16}, {200, 32}};
  nlohmann::json out;
  nlohmann::json rows = nlohmann::json::array();
  // log(time per frame set) against log(markers x cameras), least squares over the sizes
  // from 25 x 8 up (the smallest is dominated by fixed costs).
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (const Size& s : sizes) {
    const int frames = ctx.quick ? 10 : (s.markers * s.cameras > 2000 ? 100 : 200);
    nlohmann::json r = BenchmarkReconstruction(s.markers, s.cameras, frames, ctx.seed);
    const double fps = r["fast"]["framesets_per_s"].get<double>();
    nlohmann::json row = {{"markers", s.markers},
                          {"cameras", s.cameras},
                          {"framesets_per_s", fps},
                          // The median frame set's rate: what a moment of another
                          // process on the core does not move.
                          {"framesets_per_s_at_p50", r["fast"]["framesets_per_s_at_p50"]},
                          {"latency_p99_us", r["fast"]["latency_p99_us"]},
                          {"correspondence_mean_us", r["fast"]["correspondence_mean_us"]},
                          {"reconstruction_mean_us", r["fast"]["reconstruction_mean_us"]},
                          {"markers_found_mean", r["fast"]["markers_found_mean"]},
                          {"rmse_mm", r["fast"]["rmse_mm"]},
                          {"id_switches", r["fast"]["id_switches"]},
                          {"papers_framesets_per_s", r["paper"]["framesets_per_s"]}};
    rows.push_back(row);
    if (s.markers * s.cameras >= 100 && fps > 0) {
      const double x = std::log(static_cast<double>(s.markers) * s.cameras), y = std::log(1 / fps);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++n;
    }
  }
  out["sizes"] = rows;
  if (n >= 2) out["loglog_growth"] = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  return out;
}

OCELLI_REGISTER_BENCH("reconstruct",
                      "association + reconstruction + 3-D tracks alone, 3x4 to 200x32 "
                      "markers x cameras, and the growth",
                      RunReconstructBench);

}  // namespace
}  // namespace ocelli
