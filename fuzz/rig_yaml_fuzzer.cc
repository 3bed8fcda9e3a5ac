// Rig files (and the camera files `ocelli calibrate` writes, which are one-camera rigs):
// camera/rig.h's ReadRig, through OpenCV's FileStorage.
#include "fuzz_input.h"
#include "ocelli/camera/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)ocelli::ReadRig(ocelli::fuzz::WriteInput(data, size, "rig.yaml"));
  return 0;
}
