// Tracker settings as text: `ocelli track --config`, the control app's editor, and the
// main's CONTROL to the nodes all go through ReadTrackerYaml.
#include "fuzz_input.h"
#include "ocelli/app/tracker_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  TrackerOptions options;
  (void)ReadTrackerYaml(std::string(fuzz::AsText(data, size)), "fuzz", &options);
  return 0;
}
