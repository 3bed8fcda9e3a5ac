// `ocelli node --config FILE`: a headless camera node (docs/cluster-setup.md).
#include <csignal>
#include <iostream>

#include "ocelli/app/cluster_run.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::atomic<bool> g_node_stop{false};

std::function<int()> SetupNode(CLI::App* app) {
  auto config = std::make_shared<std::string>();
  app->add_option("--config", *config, "node YAML")->required();
  return [=]() {
    Result<NodeConfig> c = ReadNodeConfig(*config);
    if (!c.ok()) {
      std::cerr << "ocelli node: " << c.status().message() << "\n";
      return kExitBadInput;
    }
    std::signal(SIGINT, [](int) { g_node_stop = true; });
    std::signal(SIGTERM, [](int) { g_node_stop = true; });
    if (Status s = RunNode(*c, g_node_stop); !s.ok()) {
      std::cerr << "ocelli node: " << s.message() << "\n";
      return s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kNotFound
                 ? kExitBadInput
                 : kExitFailure;
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("node", "run a camera node: capture, detect, 2-D track, send to the main",
                        SetupNode);

}  // namespace
}  // namespace ocelli
