// `ocelli main --config FILE [--json]`: the main (docs/cluster-setup.md).
#include <chrono>
#include <csignal>
#include <iostream>
#include <thread>

#include "ocelli/app/cluster_run.h"
#include "ocelli/exe/command.h"
#include "ocelli/server/control_app.h"

namespace ocelli {
namespace {

std::atomic<bool> g_main_stop{false};
std::atomic<bool> g_main_run_stop{false};  // POST /api/run stop: the run ends, the app stays

std::function<int()> SetupMain(CLI::App* app) {
  auto config = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  app->add_option("--config", *config, "main YAML")->required();
  app->add_flag("--json", *json, "print the final status as one JSON object");
  auto force = std::make_shared<bool>(false);
  app->add_flag("--force", *force, "overwrite the outputs of an earlier run in the config's out");
  struct Web {
    int port = -1;
    std::string bind = "127.0.0.1", root;
  };
  auto web = std::make_shared<Web>();
  app->add_option("--port", web->port, "serve the control app on this port (0: any free one)");
  app->add_option("--bind", web->bind, "control app address (not loopback: a token is required)")
      ->capture_default_str();
  app->add_option("--web-root", web->root, "the built page (default: next to the binary)");
  return [=]() {
    Result<MainConfig> c = ReadMainConfig(*config);
    if (!c.ok()) {
      std::cerr << "ocelli main: " << c.status().message() << "\n";
      return kExitBadInput;
    }
    c->force = *force;
    std::signal(SIGINT, [](int) { g_main_stop = true; });
    std::signal(SIGTERM, [](int) { g_main_stop = true; });
    MainHooks hooks;
    std::unique_ptr<ControlApp> control;
    if (web->port >= 0) {
      Result<ControlAppOptions> o =
          ControlAppOptionsFor(*c, web->bind, web->port, web->root, &g_main_run_stop);
      Result<std::unique_ptr<ControlApp>> started =
          o.ok() ? ControlApp::Start(*o) : Result<std::unique_ptr<ControlApp>>(o.status());
      if (!started.ok()) {
        std::cerr << "ocelli main: control app: " << started.status().message() << "\n";
        return kExitFailure;
      }
      control = std::move(*started);
      hooks = control->hooks();
      hooks.should_stop = [] { return g_main_run_stop.load(); };
      std::cerr << "ocelli main: control app at " << control->url() << std::endl;
    }
    Result<MainRunResult> r = RunMain(*c, g_main_stop, hooks);
    if (!r.ok()) {
      std::cerr << "ocelli main: " << r.status().message() << "\n";
      return r.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
    }
    nlohmann::json j = ToJson(r->status);
    j["wall_s"] = r->wall_s;
    j["peak_rss_bytes"] = r->peak_rss_bytes;
    j["track_rows"] = r->track_rows;
    if (*json) {
      std::cout << j.dump() << "\n";
    } else {
      std::cout << "frame sets: " << r->status.frame_sets_processed << " ("
                << r->status.assembler.complete << " complete, " << r->status.assembler.incomplete
                << " with cameras missing), " << r->track_rows << " track rows, latency p50 "
                << r->status.latency_p50_ms << " ms p99 " << r->status.latency_p99_ms << " ms\n";
    }
    if (control && g_main_run_stop && !g_main_stop) {
      // Ended from the page: its recordings stay downloadable until Ctrl-C.
      std::cerr << "ocelli main: the run is over; the control app stays at " << control->url()
                << " until Ctrl-C" << std::endl;
      while (!g_main_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("main", "run the main: trigger, assemble frame sets, reconstruct, track",
                        SetupMain);

}  // namespace
}  // namespace ocelli
