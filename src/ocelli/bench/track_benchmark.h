// The single-process tracker end to end on pre-rendered frames (4 cameras 640x480, 3
// spheres): frame sets per second, per stage, latency, memory; and association +
// reconstruction alone for 100 markers x 16 cameras (reconstruct_benchmark.h).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace ocelli {

struct TrackBenchmarkOptions {
  double seconds = 2.0;  // rough time budget per measured item
  bool quick = false;    // smaller problem sizes, for smoke tests
  uint64_t seed = 1;
};

nlohmann::json RunTrackBenchmark(const TrackBenchmarkOptions& options);

}  // namespace ocelli
