// Rigid-body definitions (docs/bodies.md): bodies/body_definition.h's ReadBodiesYaml,
// which also runs CheckBodySet (the symmetry search) on what it read.
#include "fuzz_input.h"
#include "ocelli/bodies/body_definition.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)ocelli::ReadBodiesYaml(ocelli::fuzz::WriteInput(data, size, "bodies.yaml"));
  return 0;
}
