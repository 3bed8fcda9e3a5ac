// `ocelli sim --list` and `ocelli sim --scenario builtin:NAME|FILE --out DIR [--frames N]
// [--seed S] [--fps F]`: renders a scenario to images with ground truth (docs/simulator.md).
#include <chrono>
#include <filesystem>
#include <iostream>

#include "ocelli/exe/command.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/limits.h"

namespace ocelli {
namespace {

std::function<int()> SetupSim(CLI::App* app) {
  struct Args {
    bool list = false;
    std::string scenario, out;
    int frames = -1;
    uint64_t seed = 1;
    double fps = 0;
    bool force = false;
  };
  auto a = std::make_shared<Args>();
  app->add_flag("--list", a->list, "print the built-in scenarios, one per line");
  app->add_option("--scenario", a->scenario, "builtin:NAME or a scenario YAML file");
  app->add_option("--out", a->out, "output directory");
  app->add_option("--frames", a->frames, "write at most N frames (default: the whole scenario)")
      ->check(FiniteIn(0, static_cast<double>(kMaxFrames)));
  app->add_option("--seed", a->seed, "noise seed (default 1)");
  app->add_option("--fps", a->fps, "override the scenario's frame rate")
      ->check(FiniteIn(0, 100'000, true));
  app->add_flag("--force", a->force, "replace what an earlier run left in --out");
  return [a]() {
    if (a->list) {
      for (const std::string& n : BuiltinScenarioNames()) std::cout << n << "\n";
      return kExitOk;
    }
    if (a->scenario.empty() || a->out.empty()) {
      std::cerr << "ocelli sim: need --list, or --scenario and --out\n";
      return kExitBadInput;
    }
    Result<Scenario> s = LoadScenario(a->scenario);
    if (!s.ok()) {
      std::cerr << s.status().message() << "\n";
      return kExitBadInput;
    }
    if (a->fps != 0) {
      if (!(a->fps > 0)) {
        std::cerr << "ocelli sim: --fps must be > 0\n";
        return kExitBadInput;
      }
      s->fps = a->fps;
    }
    // Frames of an earlier run left beside this one's would be read as part of it (a
    // shorter run keeps the old run's later frames).
    namespace fs = std::filesystem;
    std::error_code ec;
    const bool existed = fs::exists(a->out, ec);
    if (existed && !fs::is_directory(a->out, ec)) {
      std::cerr << "ocelli sim: --out " << a->out << " is not a folder\n";
      return kExitBadInput;
    }
    const bool used = existed && !fs::is_empty(a->out, ec);
    if (used && !a->force) {
      std::cerr << "ocelli sim: --out " << a->out
                << " is not empty (an earlier run?); choose another folder or give --force\n";
      return kExitBadInput;
    }
    auto remove_outputs = [&] {
      for (const fs::directory_entry& e : fs::directory_iterator(a->out, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("cam", 0) == 0 || name == "rig.yaml" ||
            name.find("truth") != std::string::npos)
          fs::remove_all(e.path(), ec);
      }
    };
    if (used) remove_outputs();
    const auto t0 = std::chrono::steady_clock::now();
    const Status st = WriteSimulation(*s, a->out, a->frames, a->seed);
    if (!st.ok()) {
      // Half a simulation is no simulation: what this run wrote goes.
      remove_outputs();
      if (!existed) fs::remove(a->out, ec);
      std::cerr << st.message() << "\n";
      return st.code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
    }
    const int n = a->frames >= 0 ? std::min(a->frames, s->NumFrames()) : s->NumFrames();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "wrote " << n << " frames x " << s->rig.cameras.size() << " cameras of " << s->name
              << " to " << a->out << " (" << secs << " s)\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("sim", "render a simulated scenario to images and ground truth", SetupSim);

}  // namespace
}  // namespace ocelli
