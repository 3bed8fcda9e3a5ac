// Scenario files (docs/scenario-format.md), parsed from text as LoadScenario does after
// reading the file; relative paths in it resolve inside the scratch folder.
#include "fuzz_input.h"
#include "ocelli/sim/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  (void)ParseScenarioYaml(std::string(fuzz::AsText(data, size)), "fuzz.yaml", fuzz::ScratchDir());
  return 0;
}
