// End to end, in one process: rendered images -> detection -> 2-D tracks -> 3-D markers,
// scored against the simulator's truth (issue 5's "Done when" on rendered scenarios).
#include <gtest/gtest.h>

#include <cstdio>

#include "ocelli/pipeline/evaluation.h"
#include "ocelli/pipeline/run_tracking.h"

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
