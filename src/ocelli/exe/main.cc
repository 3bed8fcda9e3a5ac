#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>

#include "ocelli/exe/command.h"

namespace ocelli {

std::vector<CommandEntry>& CommandRegistry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

}  // namespace ocelli

int main(int argc, char** argv) {
  using namespace ocelli;
  CLI::App app("ocelli: real-time multi-camera 3-D tracker of spherical markers", "ocelli");
  app.require_subcommand(1);
  app.set_version_flag("--version", "ocelli 0.1.0");
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "log debug messages");

  auto& registry = CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const CommandEntry& a, const CommandEntry& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs;
  for (const CommandEntry& entry : registry) {
    CLI::App* sub = app.add_subcommand(entry.name, entry.description);
    runs.emplace_back(sub, entry.setup(sub));
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  // Logs go to stderr: stdout carries a command's result (tables, `--json` objects).
  spdlog::set_default_logger(spdlog::stderr_color_mt("ocelli"));
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");

  for (auto& [sub, run] : runs) {
    if (sub->parsed()) {
      try {
        return run();
      } catch (const std::exception& e) {
        std::cerr << "ocelli " << sub->get_name() << ": internal error: " << e.what() << "\n";
        return kExitFailure;
      }
    }
  }
  return kExitBadInput;
}
