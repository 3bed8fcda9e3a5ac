// `ocelli cameras list [--fake] [--json]`: the GigE Vision / USB3 Vision cameras Aravis
// sees. `ocelli cameras grab --devices ID[,ID...] --out DIR [--frames N] ...`: captures
// N frame sets on the papers' trigger (software trigger to the first camera, the others
// following) into DIR/cam<k>/<frame:06d>.png, the folder layout `ocelli track --source
// dir:DIR` and `ocelli detect --in DIR` read.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "ocelli/capture/aravis_source.h"
#include "ocelli/exe/command.h"
#include "ocelli/io/frame_folder.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

struct GrabFlags {
  std::string devices, ids, out, follower_trigger = "Software";
  int frames = 10, width = 0, height = 0, timeout_ms = 1000;
  double exposure_us = 0, gain_db = -1;
  bool fake = false, json = false;
};

int RunList(bool fake, bool json) {
  const std::vector<AravisDeviceInfo> devices = ListAravisDevices(fake);
  nlohmann::json out = nlohmann::json::array();
  for (const AravisDeviceInfo& d : devices) {
    out.push_back({{"device_id", d.device_id},
                   {"protocol", d.protocol},
                   {"vendor", d.vendor},
                   {"model", d.model},
                   {"serial", d.serial},
                   {"address", d.address}});
  }
  if (json) {
    std::cout << out.dump() << "\n";
  } else if (devices.empty()) {
    std::cout << "no cameras found (GigE Vision: same subnet? USB3 Vision: permissions?)\n";
  } else {
    for (const AravisDeviceInfo& d : devices) {
      std::cout << d.device_id << "  " << d.protocol << "  " << d.vendor << " " << d.model
                << "  serial " << d.serial << "  " << d.address << "\n";
    }
  }
  return kExitOk;
}

int RunGrab(const GrabFlags& f) {
  AravisSourceOptions o;
  o.enable_fake_interface = f.fake;
  o.follower_trigger = f.follower_trigger;
  o.width = f.width;
  o.height = f.height;
  o.exposure_us = f.exposure_us;
  o.gain_db = f.gain_db;
  o.timeout_ms = f.timeout_ms;
  const std::vector<std::string> devices = Split(f.devices, ',');
  const std::vector<std::string> ids =
      f.ids.empty() ? std::vector<std::string>{} : Split(f.ids, ',');
  if (!ids.empty() && ids.size() != devices.size()) {
    std::cerr << "ocelli cameras grab: --ids must give one id per device\n";
    return kExitBadInput;
  }
  for (size_t i = 0; i < devices.size(); ++i) {
    int64_t id = static_cast<int64_t>(i);
    if (!ids.empty()) {
      try {
        id = std::stoll(ids[i]);
      } catch (...) {
        std::cerr << "ocelli cameras grab: --ids: '" << ids[i] << "' is not a number\n";
        return kExitBadInput;
      }
    }
    o.cameras.push_back({devices[i], CameraId(id)});
  }
  if (f.frames < 1) {
    std::cerr << "ocelli cameras grab: --frames must be >= 1\n";
    return kExitBadInput;
  }
  auto src = AravisSource::Open(o);
  if (!src.ok()) {
    std::cerr << "ocelli cameras grab: " << src.status().message() << "\n";
    return src.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
  }
  std::error_code ec;
  for (const auto& c : o.cameras) {
    fs::create_directories(fs::path(f.out) / CameraFolderName(c.camera_id.value), ec);
    if (ec) {
      std::cerr << "ocelli cameras grab: " << f.out << ": " << ec.message() << "\n";
      return kExitFailure;
    }
  }
  int64_t written = 0, failed = 0;
  for (int k = 0; k < f.frames; ++k) {
    for (const CapturedFrame& frame : (*src)->Capture(k)) {
      if (!frame.status.ok()) {
        ++failed;
        std::cerr << "frame " << k << ": " << frame.status.message() << "\n";
        continue;
      }
      const fs::path path = FrameImagePath(f.out, frame.camera_id.value, k);
      if (!cv::imwrite(path.string(), frame.image)) {
        std::cerr << "ocelli cameras grab: cannot write " << path.string() << " (disk full?)\n";
        return kExitFailure;
      }
      ++written;
    }
  }
  nlohmann::json out = {{"out", f.out},
                        {"frames", f.frames},
                        {"images_written", written},
                        {"frames_missing", failed},
                        {"source", (*src)->description()}};
  if (f.json) {
    std::cout << out.dump() << "\n";
  } else {
    std::cout << "wrote " << written << " images to " << f.out << " (" << failed << " missing)\n";
  }
  return failed == 0 ? kExitOk : kExitFailure;
}

std::function<int()> SetupCameras(CLI::App* app) {
  auto list_fake = std::make_shared<bool>(false);
  auto list_json = std::make_shared<bool>(false);
  auto grab = std::make_shared<GrabFlags>();
  CLI::App* list = app->add_subcommand("list", "the cameras Aravis sees");
  list->add_flag("--fake", *list_fake, "include Aravis' built-in fake camera (Fake_1)");
  list->add_flag("--json", *list_json, "print one JSON array");
  CLI::App* g = app->add_subcommand("grab", "capture frame sets into DIR/cam<k>/<frame>.png");
  g->add_option("--devices", grab->devices, "device ids, the primary first (see `list`)")
      ->required();
  g->add_option("--ids", grab->ids, "camera ids for the devices (default 0, 1, ...)");
  g->add_option("--out", grab->out, "output folder")->required();
  g->add_option("--frames", grab->frames, "frame sets to capture")->capture_default_str();
  g->add_option("--follower-trigger", grab->follower_trigger,
                "Software | Line0..Line3 (the followers' input cabled to the primary)")
      ->capture_default_str();
  g->add_option("--width", grab->width, "region width from (0, 0) (0: full sensor)");
  g->add_option("--height", grab->height, "region height");
  g->add_option("--exposure-us", grab->exposure_us, "exposure (0: keep the camera's)");
  g->add_option("--gain-db", grab->gain_db, "gain (negative: keep the camera's)");
  g->add_option("--timeout-ms", grab->timeout_ms, "wait per frame")->capture_default_str();
  g->add_flag("--fake", grab->fake, "enable Aravis' built-in fake camera (Fake_1)");
  g->add_flag("--json", grab->json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    if (list->parsed()) return RunList(*list_fake, *list_json);
    return RunGrab(*grab);
  };
}

OCELLI_REGISTER_COMMAND("cameras", "real cameras through Aravis: list, grab", SetupCameras);

}  // namespace
}  // namespace ocelli
