// `ocelli bench associate`: associations per second of the papers' best-first search,
// the exact A* variant and Hungarian for 3..200 markers (track/benchmark.h).
#include "ocelli/bench/associate_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

nlohmann::json RunAssociate(const BenchContext& ctx) {
  AssociateBenchOptions options;
  options.seed = ctx.seed;
  options.seconds_per_item = ctx.seconds / 4;
  if (ctx.quick) {
    options.marker_counts = {3, 10};
    options.scenes_per_count = 4;
    options.seconds_per_item = 0.02;
  }
  const AssociateBenchResult r = RunAssociateBench(options);
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) {
    rows.push_back({{"method", row.method},
                    {"markers", row.markers},
                    {"associations_per_s", row.associations_per_s},
                    {"mean_time_us", row.mean_time_us},
                    {"mean_nodes_expanded", row.mean_nodes_expanded},
                    {"optimal_fraction", row.optimal_fraction},
                    {"budget_exhausted_scenes", row.budget_exhausted},
                    {"scenes", row.scenes}});
  }
  nlohmann::json growth = nlohmann::json::object();
  for (const auto& m : r.methods) growth[m.method] = m.growth_exponent;
  return {{"rows", rows},
          {"growth_exponent", growth},
          {"baseline", "hungarian (same scenes, same run); optimal_fraction is against it"},
          {"scene",
           {{"image_width_px", options.image_width_px},
            {"image_height_px", options.image_height_px},
            {"prediction_noise_px", options.prediction_noise_px},
            {"miss_rate", options.miss_rate},
            {"clutter_rate", options.clutter_rate},
            {"C_px", options.association.C},
            {"d_max_px", options.association.d_max},
            {"max_nodes", options.association.max_nodes},
            {"exact_max_nodes", options.association.exact_max_nodes}}}};
}

OCELLI_REGISTER_BENCH("associate",
                      "2-D association: papers' best-first search vs exact A* vs Hungarian",
                      RunAssociate);

}  // namespace
}  // namespace ocelli
