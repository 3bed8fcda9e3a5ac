// Frame-set assembly: complete sets go out at once, missing cameras cost one deadline,
// order is kept, memory is bounded, late data is counted, not used, and the deadline
// follows how late data comes.
#include "ocelli/cluster/assembler.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

constexpr int64_t kMs = 1'000'000;

CameraObservations Obs(int64_t seq, int64_t cam, double u = 1) {
  CameraObservations o;
  o.sequence = seq;
  o.camera_id = CameraId(cam);
  Observation2d d;
  d.uv_px = Eigen::Vector2d(u, 2);
  o.observations.push_back(d);
  return o;
}

std::vector<CameraId> Cams(std::initializer_list<int64_t> ids) {
  std::vector<CameraId> v;
  for (int64_t i : ids) v.push_back(CameraId(i));
  return v;
}

TEST(Assembler, CompleteSetIsReleasedAtOnceWithCamerasSorted) {
  FrameSetAssembler a({/*deadline_ns=*/100 * kMs, /*max_open=*/8});
  a.Open(0, 0.0, Cams({2, 0, 1}), 0);
  EXPECT_TRUE(a.Add(Obs(0, 1), 0, 10, 1));
  EXPECT_TRUE(a.Add(Obs(0, 2), 0, 30, 1));
  EXPECT_TRUE(a.Poll(2).empty());
  EXPECT_TRUE(a.Add(Obs(0, 0), 0, 20, 2));
  std::vector<AssembledSet> out = a.Poll(3);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].complete);
  ASSERT_EQ(out[0].frame_set.cameras.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(out[0].frame_set.cameras[i].camera_id, CameraId(i));
  EXPECT_EQ(out[0].first_sent_wall_ns, 10);
  EXPECT_EQ(out[0].last_sent_wall_ns, 30);
  EXPECT_EQ(a.stats().complete, 1u);
}

TEST(Assembler, MissingCameraCostsOneDeadlineAndOrderIsKept) {
  FrameSetAssembler a({100 * kMs, 8});
  a.Open(0, 0.0, Cams({0, 1}), 0);
  a.Open(1, 0.1, Cams({0, 1}), 10 * kMs);
  a.Add(Obs(0, 0), 0, 0, 1 * kMs);  // camera 1 never reports for set 0
  a.Add(Obs(1, 0), 0, 0, 11 * kMs);
  a.Add(Obs(1, 1), 0, 0, 12 * kMs);  // set 1 complete, but waits behind set 0
  EXPECT_TRUE(a.Poll(50 * kMs).empty());
  EXPECT_EQ(*a.NextDeadlineNs(), 100 * kMs);
  std::vector<AssembledSet> out = a.Poll(100 * kMs);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].frame_set.sequence, 0);
  EXPECT_FALSE(out[0].complete);
  EXPECT_EQ(out[0].missing, Cams({1}));
  EXPECT_EQ(out[0].frame_set.cameras.size(), 1u);
  EXPECT_EQ(out[1].frame_set.sequence, 1);
  EXPECT_TRUE(out[1].complete);
  // Camera 1's data for set 0 arrives after all: late, counted, not used.
  EXPECT_FALSE(a.Add(Obs(0, 1), 0, 0, 101 * kMs));
  EXPECT_EQ(a.stats().late, 1u);
  EXPECT_EQ(a.stats().incomplete, 1u);
}

TEST(Assembler, ForgottenCameraStopsTheWait) {
  FrameSetAssembler a({100 * kMs, 8});
  a.Open(0, 0.0, Cams({0, 1}), 0);
  a.Add(Obs(0, 0), 0, 0, 1);
  a.ForgetCamera(CameraId(1));
  std::vector<AssembledSet> out = a.Poll(2);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].missing, Cams({1}));
}

TEST(Assembler, BoundedOpenSetsReleaseTheOldest) {
  FrameSetAssembler a({1000 * kMs, 4});
  for (int s = 0; s < 10; ++s) a.Open(s, 0, Cams({0}), s);
  EXPECT_EQ(a.open_count(), 4u);
  std::vector<AssembledSet> out = a.Poll(20);
  ASSERT_EQ(out.size(), 6u);
  for (int s = 0; s < 6; ++s) EXPECT_EQ(out[s].frame_set.sequence, s);
  EXPECT_EQ(a.stats().forced, 6u);
}

TEST(Assembler, DuplicatesUnexpectedAndFreeRunningOpen) {
  FrameSetAssembler a({100 * kMs, 8});
  EXPECT_FALSE(a.Add(Obs(3, 0), 0, 0, 0));  // no such set, triggered mode
  EXPECT_EQ(a.stats().unexpected, 1u);
  const std::vector<CameraId> online = Cams({0, 1});
  EXPECT_TRUE(a.Add(Obs(3, 0, 5), 0.1, 0, 0, &online));  // free-running: opens set 3
  EXPECT_FALSE(a.Add(Obs(3, 0, 6), 0.1, 0, 0, &online));
  EXPECT_EQ(a.stats().duplicates, 1u);
  EXPECT_FALSE(a.Add(Obs(3, 7), 0.1, 0, 0, &online));
  EXPECT_EQ(a.stats().unexpected, 2u);
  EXPECT_TRUE(a.Add(Obs(3, 1), 0.1, 0, 0, &online));
  std::vector<AssembledSet> out = a.Poll(1);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].frame_set.cameras[0].observations[0].uv_px.x(), 5);  // the first copy
}

// The deadline follows the arrivals: a camera that was late once (its data came after its
// set had gone out) is waited for that long, twice over, in the sets after; never beyond
// max_deadline_ns, and what is seen fades.
TEST(Assembler, DeadlineFollowsTheLatestArrival) {
  AssemblerOptions o;
  o.deadline_ns = 100 * kMs;
  o.max_deadline_ns = 400 * kMs;
  o.arrival_half_life_ns = 60'000 * kMs;
  FrameSetAssembler a(o);
  EXPECT_EQ(a.DeadlineNs(), 100 * kMs);
  // Arrivals within milliseconds: the deadline stays deadline_ns.
  a.Open(0, 0, Cams({0, 1}), 0);
  a.Add(Obs(0, 0), 0, 0, 1 * kMs);
  a.Add(Obs(0, 1), 0, 0, 3 * kMs);
  EXPECT_EQ(a.Poll(3 * kMs).size(), 1u);
  EXPECT_EQ(a.DeadlineNs(), 100 * kMs);
  // Camera 1 comes 150 ms after set 1 opened: the set went out without it at 100 ms.
  a.Open(1, 0, Cams({0, 1}), 1000 * kMs);
  a.Add(Obs(1, 0), 0, 0, 1001 * kMs);
  ASSERT_EQ(a.Poll(1100 * kMs).size(), 1u);
  EXPECT_FALSE(a.Add(Obs(1, 1), 0, 0, 1150 * kMs));
  EXPECT_EQ(a.stats().late, 1u);
  EXPECT_NEAR(a.DeadlineNs(), 300 * kMs, 1 * kMs);
  EXPECT_NEAR(a.stats().deadline_ns, 300 * kMs, 1 * kMs);
  // The next time it is as late, its set waits for it and is complete.
  a.Open(2, 0, Cams({0, 1}), 2000 * kMs);
  a.Add(Obs(2, 0), 0, 0, 2001 * kMs);
  EXPECT_TRUE(a.Poll(2100 * kMs).empty());
  EXPECT_EQ(*a.NextDeadlineNs(), 2000 * kMs + a.DeadlineNs());
  EXPECT_TRUE(a.Add(Obs(2, 1), 0, 0, 2150 * kMs));
  std::vector<AssembledSet> out = a.Poll(2150 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].complete);
  // A camera that stops altogether costs at most max_deadline_ns, however late the last
  // arrival was.
  a.Open(3, 0, Cams({0, 1}), 3000 * kMs);
  a.Add(Obs(3, 0), 0, 0, 3300 * kMs);
  EXPECT_EQ(a.DeadlineNs(), 400 * kMs);
  EXPECT_TRUE(a.Poll(3399 * kMs).empty());
  out = a.Poll(3400 * kMs);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].complete);
  // Fast arrivals for four half-lives: back to deadline_ns.
  for (int s = 4; s < 10; ++s) {
    const int64_t at = (s - 3) * 60'000 * kMs;
    a.Open(s, 0, Cams({0, 1}), at);
    a.Add(Obs(s, 0), 0, 0, at + 1 * kMs);
    a.Add(Obs(s, 1), 0, 0, at + 1 * kMs);
    EXPECT_EQ(a.Poll(at + 1 * kMs).size(), 1u);
  }
  EXPECT_EQ(a.DeadlineNs(), 100 * kMs);
}

TEST(Assembler, AMaxDeadlineUpToTheDeadlineKeepsItFixed) {
  AssemblerOptions o;
  o.deadline_ns = 100 * kMs;
  o.max_deadline_ns = 0;
  FrameSetAssembler a(o);
  a.Open(0, 0, Cams({0, 1}), 0);
  a.Add(Obs(0, 0), 0, 0, 1 * kMs);
  ASSERT_EQ(a.Poll(100 * kMs).size(), 1u);
  EXPECT_FALSE(a.Add(Obs(0, 1), 0, 0, 300 * kMs));
  EXPECT_EQ(a.DeadlineNs(), 100 * kMs);
}

}  // namespace
}  // namespace ocelli
