// `ocelli bench cluster`: frame sets per second through the main with 4 nodes at full
// rate, latency, peak RSS; against the single-process stages (cluster/benchmark.h).
// Built when the cluster layer has its pipeline roles (OCELLI_HAVE_CLUSTER_RUN).
#ifdef OCELLI_HAVE_CLUSTER_RUN
#include "ocelli/cluster/benchmark.h"
#include "ocelli/cluster/process.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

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
#endif  // OCELLI_HAVE_CLUSTER_RUN
