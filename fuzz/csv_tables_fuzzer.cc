// The CSV tables (io/csv_tables.h): the first byte chooses tracks.csv, detections.csv
// (`ocelli track --source detections:`), truth.csv or bodies.csv for the rest.
#include "fuzz_input.h"
#include "ocelli/io/csv_tables.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  if (size == 0) return 0;
  const std::string path = fuzz::WriteInput(data + 1, size - 1, "table.csv");
  switch (data[0] & 3) {
    case 0:
      (void)ReadTracksCsv(path);
      break;
    case 1:
      (void)ReadDetectionsCsv(path);
      break;
    case 2:
      (void)ReadTruthCsv(path);
      break;
    default:
      (void)ReadBodiesCsv(path);
      break;
  }
  return 0;
}
