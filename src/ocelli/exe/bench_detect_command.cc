// `ocelli bench detect`: the measuring code is in detect/benchmark.h.
#include "ocelli/bench/detect_benchmark.h"
#include "ocelli/exe/bench.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

nlohmann::json RunBenchDetect(const BenchContext& ctx) {
  DetectBenchmarkOptions o;
  o.frames = ctx.quick ? 10 : 100;
  o.seconds = ctx.quick ? 0.05 : ctx.seconds;
  o.seed = ctx.seed;
  return RunDetectBenchmark(o);
}

OCELLI_REGISTER_BENCH("detect",
                      "sphere detectors (fast blob, our CHT, cv::HoughCircles) vs a read pass, "
                      "640x480, 3 spheres, one core",
                      RunBenchDetect);

}  // namespace
}  // namespace ocelli
