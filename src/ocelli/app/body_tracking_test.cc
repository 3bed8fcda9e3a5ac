// End to end through `ocelli track` (RunTracking): the built-in body scenarios rendered on
// the papers' rig, detected, reconstructed, the bodies identified and posed, against the
// simulator's true poses (bodies_truth.csv).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "ocelli/app/body_define.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/pipeline/evaluation.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("ocelli_body_tracking_test_" + name);
  fs::remove_all(d);
  return d.string();
}

struct Case {
  const char* scenario;
  int bodies;
};

class BodyScenarioTest : public ::testing::TestWithParam<Case> {};

// The bounds: position <= 0.1 mm and orientation <= 0.05 deg RMS on the papers'
// rig, every frame found, no swap (a body's pose nearer another body's truth).
TEST_P(BodyScenarioTest, PosesMatchTheTruth) {
  const Case c = GetParam();
  TrackRunOptions o;
  o.source = std::string("sim:builtin:") + c.scenario;
  o.bodies = "scenario";
  o.out_dir = TempDir(c.scenario);
  auto r = RunTracking(o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const nlohmann::json& b = r->summary["bodies"];
  SCOPED_TRACE(b.dump());
  EXPECT_EQ(b["defined"], c.bodies);
  EXPECT_EQ(b["swaps"], 0);
  EXPECT_EQ(b["predicted_rows"], 0);
  EXPECT_DOUBLE_EQ(b["coverage"].get<double>(), 1.0);
  EXPECT_LE(b["position_rmse_mm"].get<double>(), 0.1);
  EXPECT_LE(b["orientation_rmse_deg"].get<double>(), 0.05);
  // The files hold what the run returned.
  auto written = ReadBodiesCsv(o.out_dir + "/bodies.csv");
  ASSERT_TRUE(written.ok()) << written.status().message();
  EXPECT_EQ(written->size(), r->bodies.size());
  auto truth = ReadBodiesCsv(o.out_dir + "/bodies_truth.csv");
  ASSERT_TRUE(truth.ok()) << truth.status().message();
  EXPECT_EQ(truth->size(), r->bodies_truth.size());
  const BodyEvaluation e = EvaluateBodies(*written, *truth);
  EXPECT_NEAR(e.position_rmse_mm, b["position_rmse_mm"].get<double>(), 1e-6);
  // Body markers carry the body ids (1000000 + 1000 b + k) in tracks.csv.
  std::set<int64_t> ids;
  for (const TrackRow& t : r->tracks) ids.insert(t.id);
  EXPECT_TRUE(ids.count(1'000'000));
  if (c.bodies > 1) {
    EXPECT_TRUE(ids.count(1'001'000));
  }
  fs::remove_all(o.out_dir);
}

INSTANTIATE_TEST_SUITE_P(Builtin, BodyScenarioTest,
                         ::testing::Values(Case{"body-wand-fast", 1}, Case{"drone-crossing-2", 2},
                                           Case{"body-occluded-1", 1}),
                         [](const auto& info) {
                           std::string n = info.param.scenario;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

// One of the body's 4 markers hidden in turn: the frames with 3 markers keep the pose.
TEST(BodyTrackingTest, OneOfFourHiddenKeepsThePose) {
  TrackRunOptions o;
  o.source = "sim:builtin:body-occluded-1";
  o.bodies = "scenario";
  auto r = RunTracking(o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  std::vector<BodyRow> three, truth_three;
  std::set<int64_t> frames_three;
  for (const BodyRow& t : r->bodies_truth) {
    if (t.n_markers == 3) {
      truth_three.push_back(t);
      frames_three.insert(t.frame);
    }
  }
  for (const BodyRow& m : r->bodies) {
    if (frames_three.count(m.frame)) {
      EXPECT_EQ(m.n_markers, 3) << "frame " << m.frame;
      three.push_back(m);
    }
  }
  ASSERT_GT(truth_three.size(), 60u);  // 4 x 0.5 s of the 5 s at 30 fps
  const BodyEvaluation e = EvaluateBodies(three, truth_three);
  EXPECT_EQ(e.measured_rows, static_cast<int64_t>(truth_three.size()));
  EXPECT_LE(e.position_rmse_mm, 0.1);
  EXPECT_LE(e.orientation_rmse_deg, 0.05);
}

// `ocelli body define --from tracks.csv`: a recording's frame defines the body, which the
// next run then finds in every frame with its design's distances.
TEST(BodyTrackingTest, DefineFromARecordingThenTrack) {
  TrackRunOptions o;
  o.source = "sim:builtin:body-wand-fast";
  o.max_frames = 20;
  o.out_dir = TempDir("define");
  auto r = RunTracking(o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  std::vector<int64_t> ids;
  for (const TrackRow& t : r->tracks)
    if (t.frame == 0) ids.push_back(t.id);
  ASSERT_EQ(ids.size(), 4u);
  BodyDefineOptions d;
  d.from_tracks = o.out_dir + "/tracks.csv";
  d.frame = 0;
  d.markers = ids;
  d.name = "wand1";
  d.out = o.out_dir + "/bodies.yaml";
  auto defs = DefineBodies(d);
  ASSERT_TRUE(defs.ok()) << defs.status().message();
  // The same body again: refused (the name), and under another name: too similar.
  EXPECT_THAT(DefineBodies(d).status().message(), ::testing::HasSubstr("already has"));
  d.name = "wand2";
  EXPECT_THAT(DefineBodies(d).status().message(), ::testing::HasSubstr("too similar"));
  // Three of its markers: they fit into wand1, so they are too similar too.
  d.markers.pop_back();
  EXPECT_THAT(DefineBodies(d).status().message(), ::testing::HasSubstr("too similar"));

  TrackRunOptions t = o;
  t.bodies = d.out;
  t.out_dir = TempDir("define_track");
  auto tracked = RunTracking(t);
  ASSERT_TRUE(tracked.ok()) << tracked.status().message();
  ASSERT_EQ(tracked->bodies.size(), 20u);
  for (const BodyRow& b : tracked->bodies) {
    EXPECT_EQ(b.body, "wand1");
    EXPECT_EQ(b.n_markers, 4);
    EXPECT_LT(b.rmse_mm, 0.3);
  }
  // The body frame of a recorded definition: world axes and the centroid at frame 0.
  EXPECT_NEAR(tracked->bodies[0].q_wxyz[0], 1.0, 1e-6);
  fs::remove_all(o.out_dir);
  fs::remove_all(t.out_dir);
}

}  // namespace
}  // namespace ocelli
