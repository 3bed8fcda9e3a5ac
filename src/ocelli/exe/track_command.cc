// `ocelli track --source ... --out DIR [--json] [--config FILE]`: the single-process
// tracker. `--print-config` writes the tracker settings (the defaults, or FILE's) instead.
#include <iostream>

#include "ocelli/app/run_outputs.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/app/tracker_config.h"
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
    std::string config;
    bool print_config = false;
    // Shortcuts for a few settings of the file; given, they override it.
    std::string detector;
    std::string center;
    std::string association;
    std::string correspondence;
    int n_min = 0;
    int threads = 1;
  };
  auto a = std::make_shared<Args>();
  app->add_option("--source", a->run.source,
                  "sim:builtin:NAME | sim:FILE | dir:DIR | video:DIR (cam<k>.avi/.mp4) | "
                  "detections:FILE.csv");
  app->add_option("--config", a->config,
                  "tracker settings (YAML, docs/tracker-config.md); flags below override it");
  app->add_flag("--print-config", a->print_config,
                "write the tracker settings (the defaults, or --config's) and exit");
  app->add_option("--rig", a->run.rig_path,
                  "rig YAML (detections: sources; dir: and video: default DIR/rig.yaml; sim: "
                  "reconstruct with it instead of the simulator's own)");
  app->add_option("--frames", a->run.max_frames, "process at most N frames")
      ->check(FiniteIn(0, static_cast<double>(kMaxFrames)));
  app->add_option("--out", a->run.out_dir, "output folder (tracks.csv, truth.csv, ...)");
  app->add_option("--formats", a->formats, "comma-separated: csv,trc,c3d");
  app->add_flag("--force", a->run.force, "overwrite the outputs of an earlier run in --out");
  app->add_option("--bodies", a->run.bodies,
                  "rigid bodies to track: bodies.yaml, or 'scenario' (a sim source's named "
                  "bodies); writes bodies.csv (docs/bodies.md)");
  app->add_option("--seed", a->run.seed, "simulator noise seed");
  app->add_option("--fps", a->run.fps, "frame rate override (sim, dir, detections)")
      ->check(FiniteIn(0, 100'000, true));
  app->add_option("--sphere-radius", a->run.sphere_radius_mm,
                  "sphere radius in mm for the centre correction (default: the scenario's, or 10)")
      ->check(FiniteIn(0, 10'000));
  CLI::Option* detector = app->add_option("--detector", a->detector, "fast | hough");
  CLI::Option* center = app->add_option(
      "--center", a->center,
      "fast detector's sphere centre: auto (per blob) | centroid | ellipse (lit balls)");
  CLI::Option* association = app->add_option("--association", a->association,
                                             "2-D association: exact | papers | hungarian");
  CLI::Option* n_min = app->add_option(
      "--n-min", a->n_min, "a marker needs more than this many cameras (the papers' n_min)");
  CLI::Option* correspondence =
      app->add_option("--correspondence", a->correspondence,
                      "3-D correspondence: seeded | papers (older names: fast, paper)");
  CLI::Option* threads = app->add_option("--threads", a->threads, "threads for the camera stages")
                             ->check(CLI::Range(0, kMaxCameras));
  app->add_flag("--json", a->json, "print the summary as one JSON object");
  return [=]() {
    a->run.formats = Split(a->formats, ',');
    // Checked before any work: a typo is not found after the whole run.
    if (Status s = ValidateOutputFormats(a->run.formats); !s.ok()) {
      std::cerr << "ocelli track: --formats: " << s.message() << "\n";
      return kExitBadInput;
    }
    TrackerOptions& t = a->run.tracker;
    if (!a->config.empty()) {
      if (Status s = ReadTrackerConfigFile(a->config, &t); !s.ok()) {
        std::cerr << "ocelli track: " << s.message() << "\n";
        return kExitBadInput;
      }
    }
    if (detector->count() > 0) t.camera.detector = a->detector;
    if (center->count() > 0 && !BlobCenterMethodFromName(a->center, &t.camera.blob.center_method)) {
      std::cerr << "ocelli track: --center must be auto, centroid or ellipse\n";
      return kExitBadInput;
    }
    if (n_min->count() > 0) t.main.tracker.correspondence.n_min_cameras = a->n_min;
    if (threads->count() > 0) t.camera_threads = a->threads;
    if (association->count() > 0 &&
        !ParseAssociationMethod(a->association, &t.camera.tracker.method)) {
      std::cerr << "ocelli track: --association must be exact, papers or hungarian\n";
      return kExitBadInput;
    }
    if (correspondence->count() > 0 &&
        !ParseCorrespondenceMethod(a->correspondence, &t.main.tracker.correspondence.method)) {
      std::cerr << "ocelli track: --correspondence must be seeded or papers\n";
      return kExitBadInput;
    }
    if (a->print_config) {
      std::cout << TrackerConfigYaml(t);
      return kExitOk;
    }
    if (a->run.source.empty()) {
      std::cerr << "ocelli track: --source is required\n";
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
