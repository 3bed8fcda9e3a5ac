// `ocelli bench cluster`: the cluster at full rate, against the single-process stages in
// the same run. A main and `nodes` nodes run as child processes on loopback (CURVE on);
// each node precomputes its cameras' observations (rendered + detected + 2-D tracked)
// and then answers triggers at once, so the main (assembly, MainStage, transport) is what
// is measured. Latency is node send (last camera of the set) -> 3-D output.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace ocelli {

struct ClusterBenchOptions {
  std::string exe;  // the ocelli binary
  int nodes = 4;
  int cameras_per_node = 4;  // 16 cameras: a 16-camera rig around the paper's volume
  int64_t frames = 600;
  bool quick = false;  // 4 nodes x 1 camera (the paper rig), 60 frames
};

nlohmann::json RunClusterBenchmark(const ClusterBenchOptions& options);

}  // namespace ocelli
