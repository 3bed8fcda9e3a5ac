// The tracker with its camera stages on two threads against the same tracker on one: each
// camera's stage is deterministic and the cameras' results are gathered in rig order, so
// the 3-D markers must be the same, bit for bit, whichever thread processed which camera.
#include "ocelli/pipeline/tracker.h"

#include <gtest/gtest.h>

#include "ocelli/capture/sim_source.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

TEST(Tracker, TwoCameraThreadsGiveTheSameMarkersAsOne) {
  Result<Scenario> scenario = LoadScenario("builtin:paper-helix-z-3");
  ASSERT_TRUE(scenario.ok()) << scenario.status().message();
  Result<std::unique_ptr<SimSource>> source =
      SimSource::Create(std::make_shared<Scenario>(*scenario), {}, 1);
  ASSERT_TRUE(source.ok()) << source.status().message();
  TrackerOptions one;
  one.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
  TrackerOptions two = one;
  two.camera_threads = 2;
  Tracker t1(scenario->rig, one), t2(scenario->rig, two);
  int markers = 0;
  for (int k = 0; k < 120; ++k) {
    const std::vector<CapturedFrame> frames = (*source)->Capture(k);
    const double t = frames.front().time_s;
    const std::vector<Marker3d> a = t1.ProcessFrames(frames, k, t);
    const std::vector<Marker3d> b = t2.ProcessFrames(frames, k, t);
    ASSERT_EQ(a.size(), b.size()) << "frame set " << k;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].id, b[i].id) << "frame set " << k;
      EXPECT_EQ(a[i].p_in_world, b[i].p_in_world) << "frame set " << k;
    }
    markers += static_cast<int>(a.size());
  }
  EXPECT_GE(markers, 3 * 110);  // the three spheres, once their tracks are confirmed
}

}  // namespace
}  // namespace ocelli
