// Recorded trajectories a scenario replays (sim/trajectory.h, RecordedMotion: a truth-
// or tracks-style CSV).
#include "fuzz_input.h"
#include "ocelli/sim/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  (void)RecordedMotion::Parse(std::string(fuzz::AsText(data, size)), "fuzz.csv");
  return 0;
}
