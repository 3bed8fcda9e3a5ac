// `ocelli rig check FILE`: reads a rig file and prints what it holds, or the error.
// `ocelli rig compare A B`: per camera (by id) how far A's centre and orientation are from
// B's (both in their files' world frames: compare rigs whose world was set the same way).
#include <cmath>
#include <cstdio>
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
  auto a_path = std::make_shared<std::string>();
  auto b_path = std::make_shared<std::string>();
  CLI::App* compare = app->add_subcommand(
      "compare", "per camera: centre distance (mm) and orientation difference (deg) of A from B");
  compare->add_option("a", *a_path, "rig YAML")->required();
  compare->add_option("b", *b_path, "rig YAML (the reference)")->required();
  compare->add_flag("--json", *json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    if (compare->parsed()) {
      Result<Rig> a = ReadRig(*a_path);
      Result<Rig> b = ReadRig(*b_path);
      for (const auto* r : {&a, &b}) {
        if (!r->ok()) {
          std::cerr << r->status().message() << "\n";
          return kExitBadInput;
        }
      }
      nlohmann::json out;
      out["a"] = *a_path;
      out["b"] = *b_path;
      out["a_world_frame"] = a->world_frame;
      out["b_world_frame"] = b->world_frame;
      double worst_mm = 0, worst_deg = 0;
      for (const Camera& ca : a->cameras) {
        const Camera* cb = b->Find(ca.camera_id);
        if (!cb) continue;
        const double d_mm = (ca.CenterInWorld() - cb->CenterInWorld()).norm();
        const double d_deg =
            ca.cam_from_world.rotation.angularDistance(cb->cam_from_world.rotation) * 180 / M_PI;
        worst_mm = std::max(worst_mm, d_mm);
        worst_deg = std::max(worst_deg, d_deg);
        out["cameras"].push_back(
            {{"id", ca.camera_id.value}, {"center_error_mm", d_mm}, {"rotation_error_deg", d_deg}});
      }
      out["worst_center_error_mm"] = worst_mm;
      out["worst_rotation_error_deg"] = worst_deg;
      if (*json) {
        std::cout << out.dump() << "\n";
      } else {
        char line[128];
        for (const auto& c : out["cameras"]) {
          std::snprintf(line, sizeof(line), "camera %lld: centre %.4f mm, orientation %.5f deg\n",
                        c["id"].get<long long>(), c["center_error_mm"].get<double>(),
                        c["rotation_error_deg"].get<double>());
          std::cout << line;
        }
        std::snprintf(line, sizeof(line), "worst: centre %.4f mm, orientation %.5f deg\n", worst_mm,
                      worst_deg);
        std::cout << line;
      }
      return kExitOk;
    }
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
