// `ocelli rig check FILE`: reads a rig file and prints what it holds, or the error.
#include <iostream>
#include <nlohmann/json.hpp>

#include "ocelli/camera/rig.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::function<int()> SetupRig(CLI::App* app) {
  auto path = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  CLI::App* check = app->add_subcommand("check", "read a rig file and print its cameras");
  check->add_option("file", *path, "rig YAML")->required();
  check->add_flag("--json", *json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    Result<Rig> rig = ReadRig(*path);
    if (!rig.ok()) {
      std::cerr << rig.status().message() << "\n";
      return kExitBadInput;
    }
    nlohmann::json out;
    out["file"] = *path;
    for (const Camera& cam : rig->cameras) {
      const Eigen::Vector3d c = cam.CenterInWorld();
      out["cameras"].push_back({{"id", cam.camera_id.value},
                                {"model", std::string(CameraModelName(cam.model_id))},
                                {"image_width", cam.width},
                                {"image_height", cam.height},
                                {"center_mm", {c.x(), c.y(), c.z()}}});
    }
    if (*json) {
      std::cout << out.dump() << "\n";
    } else {
      for (const auto& c : out["cameras"]) {
        std::cout << "camera " << c["id"] << ": " << c["model"].get<std::string>() << " "
                  << c["image_width"] << "x" << c["image_height"] << " centre "
                  << c["center_mm"].dump() << " mm\n";
      }
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("rig", "inspect rig files", SetupRig);

}  // namespace
}  // namespace ocelli
