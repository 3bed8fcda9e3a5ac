// `ocelli bench track`: the measuring code is in bench/track_benchmark.h.
#include "ocelli/bench/track_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

nlohmann::json RunTrackBench(const BenchContext& ctx) {
  return RunTrackBenchmark({ctx.seconds, ctx.quick, ctx.seed});
}

OCELLI_REGISTER_BENCH("track", "single-process tracker end to end; reconstruction 100x16",
                      RunTrackBench);

}  // namespace
}  // namespace ocelli
