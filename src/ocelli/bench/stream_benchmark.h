// The live stream under load: latency from the tracker's output to a subscriber process
// (CLOCK_MONOTONIC on one host) at 1,000 frame sets/s, and the tracker's throughput with
// subscriber processes against the same run without a stream.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace ocelli {

struct StreamBenchmarkOptions {
  std::string exe;  // the ocelli binary, for the subscriber processes (`stream listen`)
  bool quick = false;
  int subscribers = 4;
  uint64_t seed = 1;
};

nlohmann::json RunStreamBenchmark(const StreamBenchmarkOptions& options);

}  // namespace ocelli
