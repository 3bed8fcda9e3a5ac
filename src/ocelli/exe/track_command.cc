// `ocelli track --source ... --out DIR [--json]`: the single-process tracker.
#include <iostream>

#include "ocelli/app/run_outputs.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/exe/command.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

std::function<int()> SetupTrack(CLI::App* app) {
  struct Args {
    TrackRunOptions run;
    std::string formats = "csv";
    bool json = false;
    std::string association = "exact";
    std::string correspondence = "seeded";
  };
  auto a = std::make_shared<Args>();
  app->add_option("--source", a->run.source,
                  "sim:builtin:NAME | sim:FILE | dir:DIR | video:DIR (cam<k>.avi/.mp4) | "
                  "detections:FILE.csv")
      ->required();
  app->add_option("--rig", a->run.rig_path,
                  "rig YAML (detections: sources; dir: and video: default DIR/rig.yaml)");
  app->add_option("--frames", a->run.max_frames, "process at most N frames")
      ->check(FiniteIn(0, static_cast<double>(kMaxFrames)));
  app->add_option("--out", a->run.out_dir, "output folder (tracks.csv, truth.csv, ...)");
  app->add_option("--formats", a->formats, "comma-separated: csv,trc,c3d");
  app->add_flag("--force", a->run.force, "overwrite the outputs of an earlier run in --out");
  app->add_option("--seed", a->run.seed, "simulator noise seed");
  app->add_option("--fps", a->run.fps, "frame rate override (sim, dir, detections)")
      ->check(FiniteIn(0, 100'000, true));
  app->add_option("--sphere-radius", a->run.sphere_radius_mm,
                  "sphere radius in mm for the centre correction (default: the scenario's, or 10)")
      ->check(FiniteIn(0, 10'000));
  app->add_option("--detector", a->run.tracker.camera.detector, "fast | hough");
  app->add_option("--association", a->association, "2-D association: exact | papers | hungarian");
  app->add_option("--n-min", a->run.tracker.main.tracker.correspondence.n_min_cameras,
                  "a marker needs more than this many cameras (the papers' n_min)");
  app->add_option("--correspondence", a->correspondence,
                  "3-D correspondence: seeded | papers (older names: fast, paper)");
  app->add_option("--threads", a->run.tracker.camera_threads, "threads for the camera stages")
      ->check(CLI::Range(0, kMaxCameras));
  app->add_flag("--json", a->json, "print the summary as one JSON object");
  return [a]() {
    a->run.formats = Split(a->formats, ',');
    // Checked before any work: a typo is not found after the whole run.
    if (Status s = ValidateOutputFormats(a->run.formats); !s.ok()) {
      std::cerr << "ocelli track: --formats: " << s.message() << "\n";
      return kExitBadInput;
    }
    if (!ParseAssociationMethod(a->association, &a->run.tracker.camera.tracker.method)) {
      std::cerr << "ocelli track: --association must be exact, papers or hungarian\n";
      return kExitBadInput;
    }
    if (!ParseCorrespondenceMethod(a->correspondence,
                                   &a->run.tracker.main.tracker.correspondence.method)) {
      std::cerr << "ocelli track: --correspondence must be seeded or papers\n";
      return kExitBadInput;
    }
    Result<TrackRunResult> r = RunTracking(a->run);
    if (!r.ok()) {
      std::cerr << "ocelli track: " << r.status().message() << "\n";
      return r.status().code() == StatusCode::kIoError ? kExitFailure : kExitBadInput;
    }
    if (a->json) {
      std::cout << r->summary.dump() << "\n";
    } else {
      std::cout << r->summary.dump(2) << "\n";
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("track", "track markers in 3-D from a simulator, images or detections",
                        SetupTrack);

}  // namespace
}  // namespace ocelli
