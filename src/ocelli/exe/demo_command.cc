// `ocelli demo [--headless] [--duration S] [--port P] [--out DIR] [--scenario builtin:NAME]`:
// a main and 2 nodes (child processes) with 2 simulated cameras each, on localhost.
#include <csignal>
#include <iostream>

#include "ocelli/app/cluster_run.h"
#include "ocelli/exe/command.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

std::atomic<bool> g_demo_stop{false};

std::function<int()> SetupDemo(CLI::App* app) {
  struct Args {
    DemoOptions demo;
    bool headless = false;
    int port = 8080;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  app->add_flag("--headless", a->headless, "no control app (for scripts)");
  app->add_option("--duration", a->demo.duration_s, "seconds of the scenario to run (0: all)");
  app->add_option("--port", a->port, "control app port")->capture_default_str();
  app->add_option("--cluster-port", a->demo.cluster_port, "port of the main's cluster socket")
      ->capture_default_str();
  app->add_option("--out", a->demo.out_dir,
                  "write tracks.csv, truth.csv, status.json, configs and logs here");
  app->add_option("--scenario", a->demo.scenario, "builtin:NAME or a scenario YAML")
      ->capture_default_str();
  app->add_option("--nodes", a->demo.nodes, "camera nodes")->capture_default_str();
  app->add_flag("--insecure", a->demo.insecure, "plaintext instead of CURVE (loopback only)");
  app->add_flag("--json", a->json, "print the summary as one JSON object");
  return [=]() {
    a->demo.exe = SelfExecutable();
    if (!a->headless) {
      std::cerr << "ocelli demo: the control app is not part of this build yet; running headless "
                   "(status: "
                << (a->demo.out_dir.empty() ? "<tmp>" : a->demo.out_dir) << "/status.json)\n";
    }
    a->demo.progress = &std::cerr;
    std::signal(SIGINT, [](int) { g_demo_stop = true; });
    std::signal(SIGTERM, [](int) { g_demo_stop = true; });
    Result<nlohmann::json> r = RunDemo(a->demo, g_demo_stop);
    if (!r.ok()) {
      std::cerr << "ocelli demo: " << r.status().message() << "\n";
      return kExitFailure;
    }
    std::cout << (a->json ? r->dump() : r->dump(2)) << "\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("demo", "a main and 2 camera nodes with simulated cameras on localhost",
                        SetupDemo);

}  // namespace
}  // namespace ocelli
