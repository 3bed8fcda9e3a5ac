// `ocelli main --config` and `ocelli node --config` files (app/cluster_config.h): the
// first byte chooses which reader gets the rest (one corpus holds both kinds).
#include "fuzz_input.h"
#include "ocelli/app/cluster_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ocelli;
  if (size == 0) return 0;
  const bool main = data[0] & 1;
  const std::string path = fuzz::WriteInput(data + 1, size - 1, main ? "main.yaml" : "node.yaml");
  if (main) {
    (void)ReadMainConfig(path);
  } else {
    (void)ReadNodeConfig(path);
  }
  return 0;
}
