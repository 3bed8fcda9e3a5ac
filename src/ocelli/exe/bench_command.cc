// `ocelli bench detect|associate|track|cluster|...|all [--json]`.
#include <iostream>

#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {

std::vector<BenchEntry>& BenchRegistry() {
  static std::vector<BenchEntry> registry;
  return registry;
}

namespace {

std::function<int()> SetupBench(CLI::App* app) {
  struct Args {
    std::string name;
    bool json = false;
    BenchContext ctx;
  };
  auto args = std::make_shared<Args>();
  app->add_option("name", args->name, "benchmark name, or 'all'")->required();
  app->add_flag("--json", args->json, "print one JSON object");
  app->add_option("--seconds", args->ctx.seconds, "time budget per measured item");
  app->add_flag("--quick", args->ctx.quick, "small problem sizes (smoke test)");
  app->add_option("--seed", args->ctx.seed, "random seed");
  app->footer([] {
    std::string s = "Benchmarks:\n";
    for (const auto& b : BenchRegistry()) s += "  " + b.name + ": " + b.description + "\n";
    return s;
  }());
  return [args]() {
    nlohmann::json out;
    bool found = false;
    for (const auto& b : BenchRegistry()) {
      if (args->name != "all" && args->name != b.name) continue;
      found = true;
      if (!args->json) std::cerr << "running bench " << b.name << "...\n";
      nlohmann::json r = b.run(args->ctx);
      if (args->name == "all") {
        out[b.name] = r;
      } else {
        out = r;
      }
    }
    if (!found) {
      std::cerr << "ocelli bench: unknown benchmark '" << args->name << "' (";
      for (const auto& b : BenchRegistry()) std::cerr << b.name << " ";
      std::cerr << "all)\n";
      return kExitBadInput;
    }
    std::cout << (args->json ? out.dump() : out.dump(2)) << "\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("bench", "benchmarks with same-run baselines", SetupBench);

}  // namespace
}  // namespace ocelli
