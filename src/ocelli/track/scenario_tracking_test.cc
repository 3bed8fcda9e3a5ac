// End-to-end 2-D tracking on rendered scenarios: the simulator renders every camera,
// the fast sphere detector finds the spheres, one Tracker2d per camera tracks them.
// Truth: the simulator's projected sphere centres (Scenario::Truth2d); a detection
// belongs to the marker whose projected centre is within kMatchPx (blob centres and
// projected centres differ by well under a pixel for unoccluded spheres); a detection
// with no such marker (a merged blob) is not counted. An ID switch is a marker whose
// track id in one camera differs from its previous one in that camera.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "ocelli/detect/frame_set_detector.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/track/tracker2d.h"

namespace ocelli {
namespace {

constexpr double kMatchPx = 3.0;

struct ScenarioReport {
  int cameras = 0;
  int frames = 0;
  int switches = 0;
  int matched = 0;    // detections matched to a marker
  int unmatched = 0;  // detections with no marker within kMatchPx
  int tracks = 0;     // tracks started, all cameras
  std::vector<int> switches_per_camera;
};

ScenarioReport TrackScenario(const std::string& name, int frames, uint64_t seed) {
  Result<Scenario> loaded = LoadScenario("builtin:" + name);
  EXPECT_TRUE(loaded.ok()) << loaded.status().message();
  ScenarioReport report;
  if (!loaded.ok()) return report;
  const Scenario& scenario = *loaded;
  const int nc = static_cast<int>(scenario.rig.cameras.size());
  report.cameras = nc;
  report.frames = std::min(frames, scenario.NumFrames());
  report.switches_per_camera.assign(nc, 0);
  std::vector<std::unique_ptr<SphereDetector>> detectors;
  std::vector<Tracker2d> trackers;
  for (int c = 0; c < nc; ++c) {
    detectors.push_back(MakeSphereDetector(DetectMethod::kFast));
    trackers.emplace_back(Tracker2dOptions{});
  }
  // (camera, marker) -> last track id; track ids seen per camera.
  std::map<std::pair<int, int64_t>, Track2dId> last;
  std::vector<int64_t> max_id(nc, -1);
  std::vector<Detection> detections;
  for (int f = 0; f < report.frames; ++f) {
    const std::vector<SphereTruth2d> truth = scenario.Truth2d(f);
    for (int c = 0; c < nc; ++c) {
      const cv::Mat image = scenario.RenderCamera(f, c, seed);
      detectors[c]->Detect(image, &detections);
      const std::vector<Observation2d> obs = trackers[c].Update(detections, scenario.FrameTime(f));
      const CameraId camera = scenario.rig.cameras[c].camera_id;
      for (const Observation2d& o : obs) {
        if (o.track_id.valid()) max_id[c] = std::max(max_id[c], o.track_id.value);
        MarkerId best;
        double best_d = kMatchPx;
        for (const SphereTruth2d& t : truth) {
          if (t.camera != camera || !t.uv_px) continue;
          const double d = (*t.uv_px - o.uv_px).norm();
          if (d < best_d) {
            best_d = d;
            best = t.marker;
          }
        }
        if (!best.valid() || !o.track_id.valid()) {
          ++report.unmatched;
          continue;
        }
        ++report.matched;
        Track2dId& previous = last[{c, best.value}];
        if (previous.valid() && previous != o.track_id) {
          ++report.switches;
          ++report.switches_per_camera[c];
        }
        previous = o.track_id;
      }
    }
  }
  for (int c = 0; c < nc; ++c) report.tracks += static_cast<int>(max_id[c] + 1);
  std::printf(
      "%s: %d frames x %d cameras, %d detections matched to markers, %d unmatched, "
      "%d tracks started, %d ID switches (per camera:",
      name.c_str(), report.frames, nc, report.matched, report.unmatched, report.tracks,
      report.switches);
  for (int s : report.switches_per_camera) std::printf(" %d", s);
  std::printf(")\n");
  return report;
}

// The papers' three-sphere body on their helix and circle: slow and well separated,
// every sphere visible in every camera: nothing may switch, and every sphere keeps one
// track per camera (3 markers x 4 cameras = 12 tracks).
TEST(ScenarioTracking, PaperHelixZ3HasNoIdSwitches) {
  const ScenarioReport r = TrackScenario("paper-helix-z-3", 240, 1);
  EXPECT_EQ(r.switches, 0);
  EXPECT_EQ(r.tracks, 3 * r.cameras);
  EXPECT_GT(r.matched, 0.99 * 3 * r.cameras * r.frames);
}

TEST(ScenarioTracking, PaperCircleXy3HasNoIdSwitches) {
  const ScenarioReport r = TrackScenario("paper-circle-xy-3", 240, 2);
  EXPECT_EQ(r.switches, 0);
  EXPECT_EQ(r.tracks, 3 * r.cameras);
  EXPECT_GT(r.matched, 0.99 * 3 * r.cameras * r.frames);
}

// Twelve spheres whose images cross in every camera (sim/builtin_scenarios.cc): the
// count is reported in docs/tracking.md; the bound keeps it from getting worse.
TEST(ScenarioTracking, Crossing12SwitchesAreCounted) {
  const ScenarioReport r = TrackScenario("crossing-12", 600, 3);
  EXPECT_EQ(r.frames, 600);
  EXPECT_GT(r.matched, 0.8 * 12 * r.cameras * r.frames);
  EXPECT_LE(r.switches, 120);  // 93 measured (seed 3, k = 15), docs/tracking.md
}

}  // namespace
}  // namespace ocelli
