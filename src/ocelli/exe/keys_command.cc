// `ocelli keys --out DIR [--name N]`: a CURVE key pair for a node or the main,
// DIR/N.key (secret, mode 0600) and DIR/N.pub (give this one to the main's allow-list).
#include <iostream>

#include "ocelli/cluster/security.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::function<int()> SetupKeys(CLI::App* app) {
  auto dir = std::make_shared<std::string>();
  auto name = std::make_shared<std::string>("ocelli");
  app->add_option("--out", *dir, "folder for N.key and N.pub")->required();
  app->add_option("--name", *name, "key name (file stem), e.g. main, node1")->capture_default_str();
  return [=]() {
    Result<CurveKeyPair> keys = GenerateCurveKeyPair();
    if (!keys.ok()) {
      std::cerr << "ocelli keys: " << keys.status().message() << "\n";
      return kExitFailure;
    }
    if (Status s = WriteKeyPair(*dir, *name, *keys); !s.ok()) {
      std::cerr << "ocelli keys: " << s.message() << "\n";
      return kExitBadInput;
    }
    std::cout << *dir << "/" << *name << ".key (secret, mode 0600)\n"
              << *dir << "/" << *name << ".pub public-key " << keys->public_z85 << "\n";
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("keys", "make a CURVE key pair for a node or the main", SetupKeys);

}  // namespace
}  // namespace ocelli
