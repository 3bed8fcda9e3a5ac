// C3D files (io/c3d.h's ReadC3d: ours and other float/integer Intel files).
#include "fuzz_input.h"
#include "ocelli/io/c3d.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)ocelli::ReadC3d(ocelli::fuzz::WriteInput(data, size, "tracks.c3d"));
  return 0;
}
