// End to end, in one process: rendered images -> detection -> 2-D tracks -> 3-D markers,
// scored against the simulator's truth on rendered scenarios.
#include "ocelli/app/run_tracking.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "ocelli/pipeline/evaluation.h"
#include "ocelli/sim/scenario.h"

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
