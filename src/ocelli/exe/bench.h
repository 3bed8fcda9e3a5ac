// `ocelli bench <name>|all --json`: each benchmark registers itself from its own file
// `src/ocelli/exe/bench_<name>_command.cc`:
//
//   nlohmann::json RunFoo(const BenchContext& ctx) { ... return {{"foo_per_s", x}, ...}; }
//   OCELLI_REGISTER_BENCH("foo", "what it measures", RunFoo);
//
// A benchmark prints nothing itself; it returns one JSON object whose fields are named
// with units (`..._per_s`, `..._px`, `..._mm`) and carries its same-run baselines.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ocelli {

struct BenchContext {
  double seconds = 2.0;  // rough time budget per measured item (--seconds)
  bool quick = false;    // smaller problem sizes (--quick), for smoke tests
  uint64_t seed = 1;
};

using BenchFunction = std::function<nlohmann::json(const BenchContext&)>;

struct BenchEntry {
  std::string name;
  std::string description;
  BenchFunction run;
};

std::vector<BenchEntry>& BenchRegistry();

struct BenchRegistrar {
  BenchRegistrar(std::string name, std::string description, BenchFunction run) {
    BenchRegistry().push_back({std::move(name), std::move(description), std::move(run)});
  }
};

}  // namespace ocelli

#define OCELLI_REGISTER_BENCH(name, description, run) \
  static ::ocelli::BenchRegistrar OCELLI_CONCAT(ocelli_bench_, __LINE__)(name, description, run)
