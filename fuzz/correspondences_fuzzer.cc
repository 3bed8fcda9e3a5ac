// Calibration inputs (calib/correspondences.h): the correspondences CSV
// (`ocelli calibrate intrinsics --correspondences`), or Willson's *_cd.dat when the
// first byte is odd.
#include "fuzz_input.h"
#include "ocelli/calib/correspondences.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  if (size == 0) return 0;
  if (data[0] & 1) {
    (void)ReadWillsonCd(fuzz::WriteInput(data + 1, size - 1, "cd.dat"));
  } else {
    (void)ReadCorrespondencesCsv(fuzz::WriteInput(data + 1, size - 1, "correspondences.csv"));
  }
  return 0;
}
