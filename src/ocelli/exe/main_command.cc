// `ocelli main --config FILE [--json]`: the main (docs/cluster-setup.md).
#include <csignal>
#include <iostream>

#include "ocelli/app/cluster_run.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::atomic<bool> g_main_stop{false};

std::function<int()> SetupMain(CLI::App* app) {
  auto config = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  app->add_option("--config", *config, "main YAML")->required();
  app->add_flag("--json", *json, "print the final status as one JSON object");
  return [=]() {
    Result<MainConfig> c = ReadMainConfig(*config);
    if (!c.ok()) {
      std::cerr << "ocelli main: " << c.status().message() << "\n";
      return kExitBadInput;
    }
    std::signal(SIGINT, [](int) { g_main_stop = true; });
    std::signal(SIGTERM, [](int) { g_main_stop = true; });
    Result<MainRunResult> r = RunMain(*c, g_main_stop);
    if (!r.ok()) {
      std::cerr << "ocelli main: " << r.status().message() << "\n";
      return kExitFailure;
    }
    nlohmann::json j = ToJson(r->status);
    j["wall_s"] = r->wall_s;
    j["peak_rss_bytes"] = r->peak_rss_bytes;
    j["track_rows"] = r->tracks.size();
    if (*json) {
      std::cout << j.dump() << "\n";
    } else {
      std::cout << "frame sets: " << r->status.frame_sets_processed << " ("
                << r->status.assembler.complete << " complete, " << r->status.assembler.incomplete
                << " with cameras missing), " << r->tracks.size() << " track rows, latency p50 "
                << r->status.latency_p50_ms << " ms p99 " << r->status.latency_p99_ms << " ms\n";
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("main", "run the main: trigger, assemble frame sets, reconstruct, track",
                        SetupMain);

}  // namespace
}  // namespace ocelli
