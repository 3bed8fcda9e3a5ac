// The main's parser of what nodes send (Main::HandleFrame calls Decode on every ZeroMQ
// frame from a peer). Beyond "no crash": a message Decode accepts passes Validate, and
// its Encode decodes again to a message that encodes the same (nothing half-checked gets
// through to the main's state).
#include <cstdlib>

#include "fuzz_input.h"
#include "ocelli/cluster/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  Result<Message> m = Decode(fuzz::AsText(data, size), "fuzz peer");
  if (!m.ok()) return 0;
  if (!Validate(*m).empty()) std::abort();
  const std::string again = Encode(*m);
  Result<Message> m2 = Decode(again, "fuzz peer (re-encoded)");
  if (!m2.ok() || Encode(*m2) != again) std::abort();
  return 0;
}
