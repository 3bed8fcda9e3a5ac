// `ocelli bench stream`: the measuring code is in bench/stream_benchmark.h.
#include "ocelli/bench/stream_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"
#include "ocelli/util/process.h"

namespace ocelli {
namespace {

nlohmann::json RunStreamBench(const BenchContext& ctx) {
  return RunStreamBenchmark({SelfExecutable(), ctx.quick, 4, ctx.seed});
}

OCELLI_REGISTER_BENCH("stream",
                      "live stream: latency to subscriber processes, throughput with them",
                      RunStreamBench);

}  // namespace
}  // namespace ocelli
