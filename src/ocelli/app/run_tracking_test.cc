// End to end, in one process: rendered images -> detection -> 2-D tracks -> 3-D markers,
// scored against the simulator's truth on rendered scenarios.
#include "ocelli/app/run_tracking.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <tuple>

#include "ocelli/pipeline/evaluation.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/sim/synthetic.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

TrackRunResult RunSource(const std::string& source, int frames, double fps = 0) {
  TrackRunOptions opts;
  opts.source = source;
  opts.max_frames = frames;
  opts.fps = fps;
  opts.seed = 7;
  auto r = RunTracking(opts);
  EXPECT_TRUE(r.ok()) << r.status().message();
  if (!r.ok()) return {};
  std::printf("%s: %s\n", source.c_str(), r->summary.dump().c_str());
  return std::move(*r);
}

// Each frame must have all three markers: coverage >= 99.9 %, no ID switch, and the
// reconstruction within 0.1 mm RMS of the true centres (4 cameras, noise sigma 2).
void ExpectPaperQuality(const TrackRunResult& r) {
  ASSERT_FALSE(r.truth.empty());
  EXPECT_GE(r.summary["coverage"].get<double>(), 0.999);
  EXPECT_EQ(r.summary["id_switches"].get<int64_t>(), 0);
  EXPECT_EQ(r.summary["markers"].get<int64_t>(), 3);
  EXPECT_LE(r.summary["rmse_mm"].get<double>(), 0.1);
  // The tracker's filtered and smoothed positions keep that quality.
  EXPECT_LE(r.summary["rmse_filtered_mm"].get<double>(), 0.1);
  EXPECT_LE(r.summary["rmse_smoothed_mm"].get<double>(), 0.1);
  EXPECT_EQ(r.summary["false_rows"].get<int64_t>(), 0);
}

TEST(Tracker, PaperHelixZThreeSpheres) {
  // 240 frames at 30 fps = 8 s of the papers' helix (0.05 rad/s, 2.5 mm/s).
  ExpectPaperQuality(RunSource("sim:builtin:paper-helix-z-3", 240));
}

TEST(Tracker, PaperCircleXyThreeSpheresFasterRate) {
  // The same motion sampled at 100 fps: the 2-D and 3-D predictions see smaller steps.
  ExpectPaperQuality(RunSource("sim:builtin:paper-circle-xy-3", 240, 100));
}

TEST(Tracker, OcclusionKeepsIds) {
  const TrackRunResult r = RunSource("sim:builtin:occlusion-3", -1);
  ASSERT_FALSE(r.truth.empty());
  EXPECT_EQ(r.summary["id_switches"].get<int64_t>(), 0);
  EXPECT_EQ(r.summary["markers"].get<int64_t>(), 3);
}

// Recorded video: the helix rendered to frames, each camera's frames packed into one
// MJPEG AVI (lossy), tracked from the videos. Truth: the simulator's centres. JPEG's
// 8x8 blocks disturb the centroids a little; the marker positions must still be within
// 0.1 mm RMS with every marker in every frame and no switch.
TEST(Tracker, FromOneVideoPerCamera) {
  namespace fs = std::filesystem;
  auto scenario = LoadScenario("builtin:paper-helix-z-3");
  ASSERT_TRUE(scenario.ok()) << scenario.status().message();
  const fs::path frames = fs::temp_directory_path() / "ocelli_video_frames";
  const fs::path videos = fs::temp_directory_path() / "ocelli_video_files";
  fs::remove_all(frames);
  fs::remove_all(videos);
  fs::create_directories(videos);
  const int n = 60;
  ASSERT_TRUE(WriteSimulation(*scenario, frames.string(), n, 7).ok());
  for (const auto& entry : fs::directory_iterator(frames)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.rfind("cam", 0) != 0) continue;
    cv::VideoWriter w;
    for (int k = 0; k < n; ++k) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.png", k);
      const cv::Mat img = cv::imread((entry.path() / file).string(), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(img.empty());
      if (!w.isOpened()) {
        ASSERT_TRUE(w.open((videos / (name + ".avi")).string(),
                           cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, img.size(), false));
        w.set(cv::VIDEOWRITER_PROP_QUALITY, 95);
      }
      w.write(img);
    }
  }
  fs::copy_file(frames / "rig.yaml", videos / "rig.yaml");
  fs::copy_file(frames / "truth.csv", videos / "truth.csv");
  const TrackRunResult r = RunSource("video:" + videos.string(), -1);
  ExpectPaperQuality(r);
  EXPECT_EQ(r.summary["unreadable_images"].get<int64_t>(), 0);
}

TEST(Tracker, BadSourceIsAClearError) {
  TrackRunOptions opts;
  opts.source = "sim:builtin:no-such-scenario";
  auto r = RunTracking(opts);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no-such-scenario"), std::string::npos);
  opts.source = "detections:/nonexistent.csv";
  r = RunTracking(opts);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--rig"), std::string::npos);
}

}  // namespace
}  // namespace ocelli

namespace ocelli {
namespace {

// Tracks the ball of the test below from noisy detections; the raw evaluation and the
// filtered and smoothed RMSE.
std::tuple<EvaluationSummary, double, double> RunBall(const Rig& rig,
                                                      const std::vector<Eigen::Vector3d>& truth,
                                                      double fps, const TrackerOptions& options);

// A far ball at the level of detections (no rendering): a 40 mm ball thrown back and
// forth under gravity (9.81 m/s^2), bouncing on the floor with restitution 0.75 (thrown
// up again when it bounces below 3 m/s), at up to 8 m/s; 3 cameras 1280x720, f = 1000 px,
// on a 15 m ring (the ball 9-21 m from them); 25 fps for 6 s; every projection with
// N(0, 2 px) noise. The user's settings are only the noise: detection.noise_sigma_px and
// the 2-D filter's measurement noise, 2 px. Truth: the simulated centres. Checked:
// coverage >= 99.5 %, one id for the ball (no switch), filtered RMSE below raw, smoothed
// <= 0.8 raw.
TEST(Tracker, FarBouncingBallFromNoisyDetections) {
  SyntheticRigOptions ro;
  ro.num_cameras = 3;
  ro.width = 1280;
  ro.height = 720;
  ro.focal_px = 1000;
  ro.distance_mm = 15000;
  ro.height_mm = 3000;
  const Rig rig = MakeRingRig(ro);
  const double fps = 25, g = 9810, e = 0.75;
  std::vector<Eigen::Vector3d> truth;
  {
    Eigen::Vector3d p(-5000, -1000, 1500), v(4000, 800, 0);
    const double h = 1e-5;
    double next = 0;
    for (double t = 0; truth.size() < 150; t += h) {
      if (t >= next - 1e-12) {
        truth.push_back(p);
        next += 1 / fps;
      }
      v.z() -= g * h;
      p += v * h;
      if (p.z() < 0 && v.z() < 0) {
        p.z() = -p.z();
        v.z() = -e * v.z();
        if (v.z() < 3000) v.z() = 7000;  // thrown up again
      }
      if (std::abs(p.x()) > 5000 && p.x() * v.x() > 0) v.x() = -v.x();  // and back
    }
  }
  TrackerOptions options;
  options.camera.sphere_radius_mm = 0;  // the detections are centres already
  options.camera.tracker.motion.measurement_std = 2.0;
  options.main.tracker.reconstruction.triangulation.sigma_px = 2.0;
  const auto [raw, rmse_f, rmse_s] = RunBall(rig, truth, fps, options);
  std::printf(
      "far bouncing ball: coverage %.4f, %lld ids, %lld switches, rmse raw %.1f filtered %.1f "
      "smoothed %.1f mm\n",
      raw.coverage, static_cast<long long>(raw.distinct_track_ids),
      static_cast<long long>(raw.id_switches), raw.rmse_mm, rmse_f, rmse_s);
  EXPECT_GE(raw.coverage, 0.995);
  EXPECT_EQ(raw.id_switches, 0);
  EXPECT_EQ(raw.distinct_track_ids, 1);
  EXPECT_LT(rmse_f, raw.rmse_mm);
  EXPECT_LE(rmse_s, 0.8 * raw.rmse_mm);
  // The same settings with the fixed gates (no widening with the noise, the speed or the
  // covariance): the ball is mostly lost, so the figures above are the gates' doing.
  TrackerOptions fixed = options;
  fixed.camera.tracker.gate_sigmas = 0;
  fixed.camera.tracker.turn_gate_factor = 0;
  fixed.main.tracker.correspondence.gate_sigmas = 0;
  fixed.main.tracker.reconstruction.reprojection_sigmas = 0;
  const EvaluationSummary fixed_raw = std::get<0>(RunBall(rig, truth, fps, fixed));
  std::printf("with fixed gates: coverage %.4f, %lld ids\n", fixed_raw.coverage,
              static_cast<long long>(fixed_raw.distinct_track_ids));
  EXPECT_LT(fixed_raw.coverage, 0.9);
}

std::tuple<EvaluationSummary, double, double> RunBall(const Rig& rig,
                                                      const std::vector<Eigen::Vector3d>& truth,
                                                      double fps, const TrackerOptions& options) {
  Tracker tracker(rig, options);
  std::mt19937_64 rng(13);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::vector<TrackRow> rows;
  std::vector<TruthRow> truth_rows;
  for (int k = 0; k < static_cast<int>(truth.size()); ++k) {
    std::vector<std::pair<CameraId, std::vector<Detection>>> dets;
    for (const Camera& cam : rig.cameras) {
      std::vector<Detection> v;
      if (auto uv = cam.ImgFromWorld(truth[k]); uv && cam.InImage(*uv)) {
        Detection d;
        d.uv_px = *uv + DrawVector2(noise, rng);
        d.radius_px = 3;
        v.push_back(d);
      }
      dets.emplace_back(cam.camera_id, std::move(v));
    }
    const double t = k / fps;
    AppendTrackRows(k, t, tracker.ProcessDetections(dets, k, t), &rows);
    truth_rows.push_back({k, t, 0, truth[k]});
  }
  SmoothTrackRows(options.main.tracker.motion, &rows);
  EvaluationOptions eo;
  eo.gate_mm = 500;  // ~10 times the raw error here
  const EvaluationSummary raw = EvaluateTracks(rows, truth_rows, eo);
  std::vector<TrackRow> filtered = rows, smoothed = rows;
  for (TrackRow& r : filtered) r.p_mm = r.filtered.p_mm;
  for (TrackRow& r : smoothed) r.p_mm = r.smoothed.p_mm;
  const double rmse_f = EvaluateTracks(filtered, truth_rows, eo).rmse_mm;
  const double rmse_s = EvaluateTracks(smoothed, truth_rows, eo).rmse_mm;
  return {raw, rmse_f, rmse_s};
}

// A ball game seen from 5-25 m (ball-far-3): throws at up to 10 m/s with bounces,
// detections scattered by 2 px, with the default settings (which assume 0.3 px: the
// tracker must find the noise itself). Truth: the simulator's ball centre. Every
// throw is one marker of its own, so one id per throw is "markers == 6 and no
// switch"; the causal filter must beat the raw points, the smoother by a fifth.
TEST(Tracker, FarFastBallWithDefaults) {
  const TrackRunResult r = RunSource("sim:builtin:ball-far-3", -1);
  ASSERT_FALSE(r.truth.empty());
  const nlohmann::json& j = r.summary;
  EXPECT_GE(j["coverage"].get<double>(), 0.995);
  EXPECT_EQ(j["markers"].get<int64_t>(), 6);
  EXPECT_EQ(j["id_switches"].get<int64_t>(), 0);
  EXPECT_EQ(j["false_rows"].get<int64_t>(), 0);
  const double raw = j["rmse_mm"].get<double>();
  EXPECT_LT(j["rmse_filtered_mm"].get<double>(), raw);
  EXPECT_LE(j["rmse_smoothed_mm"].get<double>(), 0.8 * raw);
  // The points scatter as 2 px at these ranges do (tens of mm), not as a lost track.
  EXPECT_LT(raw, 80.0);
  // The noise the tracker settled on is the scenario's, within a fifth.
  EXPECT_NEAR(j["noise_sigma_px"].get<double>(), 2.0, 0.4);
}

}  // namespace
}  // namespace ocelli
