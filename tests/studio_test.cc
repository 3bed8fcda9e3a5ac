// A motion-capture studio unlike the papers' scene (studio-8: 8 cameras of 1280x1024 at
// 3.5 m, 40 markers of 14 mm on four walking figures, 1.6-3 px in the images, each
// figure losing one marker at a time for 0.8 s), rendered and tracked end to end with
// the default settings.
//
// Truth: the simulator's marker centres and, per frame, which cameras see each marker
// whole and unoccluded (Scenario::Truth2d). Checked, over the marker-frames seen by two
// cameras or more: coverage >= 99.9 %, no id switch (a marker back after its 0.8 s gap
// keeps its id), no error over 1 mm, and the raw RMSE within 1.1 times the Cramer-Rao
// bound of the cameras that see each marker, at the detection noise measured on the
// same images (detections against the true projected centres).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "ocelli/app/run_tracking.h"
#include "ocelli/pipeline/camera_stage.h"
#include "ocelli/pipeline/evaluation.h"
#include "ocelli/recon/triangulate.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

constexpr int kFrames = 301;  // the whole 10 s: twelve 0.8 s gaps per figure
constexpr uint64_t kSeed = 3;

TEST(Studio, EightCamerasFortySmallMarkersWithGaps) {
  Result<Scenario> loaded = LoadScenario("builtin:studio-8");
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  const Scenario& scenario = *loaded;

  TrackRunOptions options;
  options.source = "sim:builtin:studio-8";
  options.max_frames = kFrames;
  options.seed = kSeed;
  Result<TrackRunResult> run = RunTracking(options);
  ASSERT_TRUE(run.ok()) << run.status().message();
  std::printf("studio-8: %s\n", run->summary.dump().c_str());

  // The marker-frames seen by >= 2 cameras, and which cameras see them.
  const std::vector<CameraProjector> projectors = MakeProjectors(scenario.rig);
  std::map<std::pair<int64_t, int64_t>, std::vector<const CameraProjector*>> seeing;
  std::map<std::pair<int64_t, int64_t>, Eigen::Vector2d> projected;  // (frame, cam * 1000 + marker)
  for (int k = 0; k < kFrames; ++k) {
    for (const SphereTruth2d& t : scenario.Truth2d(k)) {
      if (!t.visibility.visible || !t.uv_px) continue;
      const int c = scenario.rig.IndexOf(t.camera);
      seeing[{k, t.marker.value}].push_back(&projectors[c]);
      projected[{k, c * 1000 + t.marker.value}] = *t.uv_px;
    }
  }
  std::vector<TruthRow> seen_truth;
  for (const TruthRow& t : run->truth) {
    auto it = seeing.find({t.frame, t.marker});
    if (it != seeing.end() && it->second.size() >= 2) seen_truth.push_back(t);
  }
  ASSERT_GT(seen_truth.size(), 0.9 * kFrames * 36);
  const EvaluationSummary seen = EvaluateTracks(run->tracks, seen_truth);
  const EvaluationSummary all = EvaluateTracks(run->tracks, run->truth);
  std::printf("seen by >= 2 cameras: %lld marker-frames, coverage %.5f, max error %.3f mm\n",
              static_cast<long long>(seen.truth_instances), seen.coverage, seen.max_error_mm);
  EXPECT_GE(seen.coverage, 0.999);
  EXPECT_EQ(all.id_switches, 0);
  EXPECT_EQ(run->summary["markers"].get<int64_t>(), 40);  // one id per marker
  EXPECT_LE(seen.max_error_mm, 1.0);

  // The detection noise on these images: the camera stage's centres against the true
  // projected centres (nearest within 1.5 px), every 10th frame.
  CameraStageOptions stage_options = options.tracker.camera;
  stage_options.sphere_radius_mm = scenario.bodies.front().radius_mm;
  double sum_sq = 0;
  int64_t n = 0;
  for (int c = 0; c < static_cast<int>(scenario.rig.cameras.size()); ++c) {
    CameraStage stage(scenario.rig.cameras[c], stage_options);
    for (int k = 0; k < kFrames; k += 10) {
      const CameraObservations obs =
          stage.Process(scenario.RenderCamera(k, c, kSeed), k, scenario.FrameTime(k), 0);
      for (const Observation2d& o : obs.observations) {
        double best = 1.5 * 1.5;
        for (const SphereBody& b : scenario.bodies) {
          for (MarkerId m : b.markers) {
            auto it = projected.find({k, c * 1000 + m.value});
            if (it == projected.end()) continue;
            best = std::min(best, (it->second - o.uv_px).squaredNorm());
          }
        }
        if (best < 1.5 * 1.5) {
          sum_sq += best;
          ++n;
        }
      }
    }
  }
  ASSERT_GT(n, 1000);
  const double sigma_px = std::sqrt(sum_sq / (2.0 * n));
  // The bound of each matched marker-frame, from the cameras that see it.
  std::map<std::pair<int64_t, int64_t>, Eigen::Vector3d> truth_at;
  for (const TruthRow& t : seen_truth) truth_at[{t.frame, t.marker}] = t.p_mm;
  double crb_trace = 0;
  int64_t points = 0;
  for (const TruthRow& t : seen_truth) {
    const auto& views = seeing[{t.frame, t.marker}];
    const std::optional<Eigen::Matrix3d> crb = PointCramerRaoBound(views, t.p_mm, sigma_px);
    if (!crb) continue;
    crb_trace += crb->trace();
    ++points;
  }
  const double bound_mm = std::sqrt(crb_trace / points);
  std::printf("detection noise %.4f px (%lld detections); CRB %.4f mm; raw RMSE %.4f mm (%.3f x)\n",
              sigma_px, static_cast<long long>(n), bound_mm, seen.rmse_mm, seen.rmse_mm / bound_mm);
  EXPECT_LE(seen.rmse_mm, 1.1 * bound_mm);
}

}  // namespace
}  // namespace ocelli
