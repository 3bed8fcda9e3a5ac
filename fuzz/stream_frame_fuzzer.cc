// The live stream's receiving side (`ocelli stream listen`, programs that read the
// stream): a protobuf frame, or JSON when the input starts with '{'.
#include "fuzz_input.h"
#include "ocelli/stream/stream_encoding.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  if (size > 0 && data[0] == '{') {
    (void)DecodeStreamJson(std::string(fuzz::AsText(data, size)));
  } else {
    (void)DecodeStreamProtobuf(data, size);
  }
  return 0;
}
