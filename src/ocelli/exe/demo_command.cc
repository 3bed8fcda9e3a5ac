// `ocelli demo [--headless] [--duration S] [--port P] [--out DIR] [--scenario builtin:NAME]`:
// a main and 2 nodes (child processes) with 2 simulated cameras each, on localhost.
#include <csignal>
#include <filesystem>
#include <iostream>
#include <thread>

#include "ocelli/app/cluster_run.h"
#include "ocelli/exe/command.h"
#include "ocelli/server/control_app.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

std::atomic<bool> g_demo_stop{false};
std::atomic<bool> g_demo_run_stop{false};  // POST /api/run stop: the run ends, the app stays

std::function<int()> SetupDemo(CLI::App* app) {
  struct Args {
    DemoOptions demo;
    bool headless = false;
    int port = 8080;
    std::string bind = "127.0.0.1";
    std::string web_root;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  app->add_flag("--headless", a->headless, "no control app (for scripts)");
  app->add_option("--duration", a->demo.duration_s, "seconds of the scenario to run (0: all)")
      ->check(FiniteIn(0, 86'400));
  app->add_option("--port", a->port, "control app port (0: any free one)")->capture_default_str();
  app->add_option("--bind", a->bind, "control app address (not loopback: a token is required)")
      ->capture_default_str();
  app->add_option("--web-root", a->web_root, "the built page (default: next to the binary)");
  app->add_option("--cluster-port", a->demo.cluster_port,
                  "port of the main's cluster socket (0: any free one)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app->add_option("--out", a->demo.out_dir,
                  "write tracks.csv, truth.csv, status.json, configs and logs here");
  app->add_option("--scenario", a->demo.scenario, "builtin:NAME or a scenario YAML")
      ->capture_default_str();
  app->add_option("--nodes", a->demo.nodes, "camera nodes")->capture_default_str();
  app->add_option("--rate", a->demo.rate_hz, "trigger rate, Hz (0: the scenario's, real time)")
      ->check(FiniteIn(0, 100'000));
  app->add_flag("--force", a->demo.force, "overwrite the tracks of an earlier run in --out");
  app->add_option("--config", a->demo.tracker_config,
                  "tracker settings for main and nodes (YAML, docs/tracker-config.md)");
  app->add_flag("--insecure", a->demo.insecure, "plaintext instead of CURVE (loopback only)");
  app->add_option(
      "--stream", a->demo.stream_protobuf,
      "publish the live stream as protobuf here (tcp://127.0.0.1:PORT; docs/stream.md)");
  app->add_option("--stream-json", a->demo.stream_json,
                  "publish the live stream as JSON here (tcp://127.0.0.1:PORT)");
  app->add_option("--osc", a->demo.stream_osc, "send the live stream as OSC to HOST:PORT (UDP)");
  app->add_flag("--json", a->json, "print the summary as one JSON object");
  return [=]() {
    a->demo.exe = SelfExecutable();
    a->demo.progress = &std::cerr;
    std::signal(SIGINT, [](int) { g_demo_stop = true; });
    std::signal(SIGTERM, [](int) { g_demo_stop = true; });
    MainHooks hooks;
    std::unique_ptr<ControlApp> control;
    if (!a->headless) {
      if (a->demo.out_dir.empty()) {
        a->demo.out_dir =
            (std::filesystem::temp_directory_path() / ("ocelli-demo-" + std::to_string(::getpid())))
                .string();
      }
      Result<ControlAppOptions> o =
          ControlAppOptionsFor(a->demo, a->bind, a->port, a->web_root, &g_demo_run_stop);
      Result<std::unique_ptr<ControlApp>> c =
          o.ok() ? ControlApp::Start(*o) : Result<std::unique_ptr<ControlApp>>(o.status());
      if (!c.ok()) {
        std::cerr << "ocelli demo: control app: " << c.status().message() << "\n";
        return kExitFailure;
      }
      control = std::move(*c);
      hooks = control->hooks();
      // The page's Stop ends the run, not the process: its recordings stay downloadable.
      hooks.should_stop = [] { return g_demo_run_stop.load(); };
      if (control->server().web_root().empty())
        std::cerr << "ocelli demo: the page is not built (make build): serving the API only\n";
      a->demo.control_url = control->url();
    }
    Result<nlohmann::json> r = RunDemo(a->demo, g_demo_stop, hooks);
    if (!r.ok()) {
      std::cerr << "ocelli demo: " << r.status().message() << "\n";
      return kExitFailure;
    }
    std::cout << (a->json ? r->dump() : r->dump(2)) << std::endl;
    if (control && !g_demo_stop) {
      // Recordings and calibration stay reachable after the scenario's end.
      std::cerr << "ocelli demo: the run is over; the control app stays at " << control->url()
                << " until Ctrl-C" << std::endl;
      while (!g_demo_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("demo", "a main and 2 camera nodes with simulated cameras on localhost",
                        SetupDemo);

}  // namespace
}  // namespace ocelli
