// `ocelli bench cluster`: frame sets per second through the main with 4 nodes at full
// rate, latency, peak RSS; against the single-process stages (cluster/benchmark.h).
#include "ocelli/bench/cluster_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

nlohmann::json RunClusterBench(const BenchContext& ctx) {
  ClusterBenchOptions o;
  o.exe = SelfExecutable();
  o.quick = ctx.quick;
  return RunClusterBenchmark(o);
}

OCELLI_REGISTER_BENCH("cluster", "main + 4 nodes (16 cameras) at full rate vs single process",
                      RunClusterBench);

}  // namespace
}  // namespace ocelli
