// `ocelli bench bodies`: rigid-body identification + pose per frame set, 10 bodies x 5
// markers among 100 loose markers (bench/bodies_benchmark.h), beside the same run's
// Kabsch on known correspondences.
#include "ocelli/bench/bodies_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

nlohmann::json RunBodies(const BenchContext& ctx) {
  BodiesBenchOptions options;
  options.seed = ctx.seed;
  options.seconds_per_row = ctx.seconds / 4;
  if (ctx.quick) {
    options.frame_sets = 8;
    options.seconds_per_row = 0.02;
  }
  const BodiesBenchResult r = RunBodiesBench(options);
  nlohmann::json rows = nlohmann::json::array();
  double baseline = 0, tracked = 0;
  for (const auto& row : r.rows) {
    rows.push_back({{"method", row.method},
                    {"mean_us_per_frame_set", row.mean_us},
                    {"p50_us_per_frame_set", row.p50_us},
                    {"p99_us_per_frame_set", row.p99_us},
                    {"frame_sets", row.frame_sets},
                    {"found_fraction", row.found_fraction},
                    {"position_rmse_mm", row.position_rmse_mm}});
    if (row.method == "kabsch_only") baseline = row.mean_us;
    if (row.method == "tracked") tracked = row.mean_us;
  }
  return {{"rows", rows},
          {"tracked_over_kabsch_only", baseline > 0 ? tracked / baseline : 0.0},
          {"goal_us_per_frame_set", 50},
          {"baseline",
           "kabsch_only: Eigen::umeyama on the known correspondences, same scenes, same run"},
          {"scene",
           {{"bodies", options.bodies},
            {"markers_per_body", options.markers_per_body},
            {"loose_markers", options.loose_markers},
            {"cameras", 4},
            {"point_sd_mm", 0.05},
            {"pixel_sd_px", 0.1}}}};
}

OCELLI_REGISTER_BENCH("bodies",
                      "rigid bodies: identification + pose of 10 bodies x 5 markers among 100 "
                      "loose markers",
                      RunBodies);

}  // namespace
}  // namespace ocelli
