// CURVE key material a main or node is pointed at (cluster/security.h): an allow list,
// or a key file when the first byte is odd.
#include "fuzz_input.h"
#include "ocelli/cluster/security.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  if (size == 0) return 0;
  if (data[0] & 1) {
    const std::string path = fuzz::WriteInput(data + 1, size - 1, "node.key");
    (void)ReadKeyPair(path);
    (void)ReadPublicKey(path);
  } else {
    (void)ReadAllowList(fuzz::WriteInput(data + 1, size - 1, "allowed_keys"));
  }
  return 0;
}
