// `ocelli detect --in DIR --out FILE.csv [--method fast|hough] [--rig RIG.yaml
// --sphere-radius MM]`: detects the spheres in every cam<k>/<frame>.png of DIR. The work
// is in detect/folder_detection.h.
#include <iostream>
#include <nlohmann/json.hpp>

#include "ocelli/app/folder_detection.h"
#include "ocelli/exe/command.h"

namespace ocelli {
namespace {

std::function<int()> SetupDetect(CLI::App* app) {
  struct Args {
    FolderDetectionOptions o;
    std::string method = "fast";
    std::string threshold = "auto";
    std::string center = "auto";
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  app->add_option("--in", a->o.in_dir, "folder with cam<k>/<frame>.png (as `ocelli sim` writes)")
      ->required();
  app->add_option("--out", a->o.out_csv, "CSV: frame,camera,u_px,v_px,radius_px,score")->required();
  app->add_option("--method", a->method, "fast (default) | hough (the papers' CHT)");
  app->add_option("--rig", a->o.rig_path, "rig YAML: enables the sphere-centre correction");
  app->add_option("--sphere-radius", a->o.sphere_radius_mm, "sphere radius, mm (with --rig)")
      ->check(FiniteIn(0, 10'000));
  app->add_option("--min-radius", a->o.blob.min_radius_px, "smallest image radius, px")
      ->check(FiniteIn(1, 5'000));
  app->add_option("--max-radius", a->o.blob.max_radius_px, "largest image radius, px")
      ->check(FiniteIn(1, 5'000));
  app->add_option("--threshold", a->threshold, "fast: auto | adaptive | fixed");
  app->add_option("--fixed-threshold", a->o.blob.fixed_threshold,
                  "fast: grey level for --threshold fixed");
  app->add_option(
      "--center", a->center,
      "fast: auto (per blob: centroid, or ellipse for unevenly lit balls) | centroid | ellipse");
  app->add_option("--threads", a->o.num_threads, "threads for the cameras of a frame (0 = auto)");
  app->add_flag("--json", a->json, "print the summary as one JSON object");
  return [a]() {
    if (!DetectMethodFromName(a->method, &a->o.method)) {
      std::cerr << "ocelli detect: --method must be fast or hough, not '" << a->method << "'\n";
      return kExitBadInput;
    }
    if (!ThresholdModeFromName(a->threshold, &a->o.blob.threshold_mode)) {
      std::cerr << "ocelli detect: --threshold must be auto, adaptive or fixed\n";
      return kExitBadInput;
    }
    if (!BlobCenterMethodFromName(a->center, &a->o.blob.center_method)) {
      std::cerr << "ocelli detect: --center must be auto, centroid or ellipse\n";
      return kExitBadInput;
    }
    a->o.hough.min_radius_px = a->o.blob.min_radius_px;
    a->o.hough.max_radius_px = a->o.blob.max_radius_px;
    if (!(a->o.blob.min_radius_px >= 1 && a->o.blob.max_radius_px > a->o.blob.min_radius_px)) {
      std::cerr << "ocelli detect: need 1 <= --min-radius < --max-radius\n";
      return kExitBadInput;
    }
    if (!(a->o.blob.fixed_threshold >= 0 && a->o.blob.fixed_threshold <= 254)) {
      std::cerr << "ocelli detect: --fixed-threshold must be a grey level 0..254, not "
                << a->o.blob.fixed_threshold << "\n";
      return kExitBadInput;
    }
    // Whatever else the flags set, checked here rather than by the detector's own checks.
    for (const std::string& e : {a->o.blob.Validate(), a->o.hough.Validate()}) {
      if (!e.empty()) {
        std::cerr << "ocelli detect: " << e << "\n";
        return kExitBadInput;
      }
    }
    Result<FolderDetectionSummary> r = DetectFolder(a->o);
    if (!r.ok()) {
      std::cerr << "ocelli detect: " << r.status().message() << "\n";
      return r.status().code() == StatusCode::kIoError ? kExitFailure : kExitBadInput;
    }
    const FolderDetectionSummary& s = *r;
    for (const std::string& e : s.errors) std::cerr << "ocelli detect: " << e << "\n";
    nlohmann::json j = {{"in", a->o.in_dir},
                        {"out", a->o.out_csv},
                        {"method", a->method},
                        {"cameras", s.num_cameras},
                        {"frames", s.num_frames},
                        {"images_read", s.images_read},
                        {"images_failed", s.images_failed},
                        {"detections", s.detections},
                        {"clipped_skipped", s.clipped},
                        {"merged_skipped", s.merged},
                        {"centers_corrected", s.corrected},
                        {"seconds", s.seconds}};
    if (a->json) {
      std::cout << j.dump() << "\n";
    } else {
      std::cout << "ocelli detect: " << s.images_read << " images (" << s.images_failed
                << " failed) in " << s.num_frames << " frames of " << s.num_cameras
                << " cameras: " << s.detections << " spheres -> " << a->o.out_csv << "\n";
    }
    return s.images_failed > 0 ? kExitFailure : kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("detect", "detect spheres in a folder of camera images", SetupDetect);

}  // namespace
}  // namespace ocelli
