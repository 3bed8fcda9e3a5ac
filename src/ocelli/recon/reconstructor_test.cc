#include "ocelli/recon/reconstructor.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "ocelli/recon/marker_tracker.h"
#include "ocelli/sim/synthetic.h"

// Counts heap allocations of this test binary, for the steady-state check below.
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace ocelli {
namespace {

// Four cameras see 3 markers; in camera 2 the observation of marker 1 is moved 15 px
// (a wrong 2-D track id, say). Ground truth: the points. The outlier is dropped and the
// marker triangulated from the other 3 within the noise; a 2-camera group whose cameras
// disagree fails instead of giving a wrong point.
TEST(Reconstructor, RejectsOutliersAndRetriangulates) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  std::mt19937_64 rng(3);
  std::vector<Eigen::Vector3d> pts = {{0, 0, 0}, {60, -40, 30}, {-50, 70, -20}};
  std::vector<int64_t> ids = {0, 1, 2};
  SyntheticObservationOptions so;
  so.shuffle = false;
  so.noise_px = 0.1;
  FrameSet fs = MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, so, &rng);
  fs.cameras[2].observations[1].uv_px += Eigen::Vector2d(15, 0);
  MultiViewCorrespondence corr(rig, CorrespondenceOptions{});
  // The tracker knows all three and the 2-D tracks carry the ids: the groups are
  // formed by id, the outlier included.
  std::vector<PredictedMarker> predicted;
  for (int k = 0; k < 3; ++k) predicted.push_back({MarkerId(k), pts[k]});
  for (auto& co : fs.cameras) {
    for (auto& o : co.observations) o.marker_id = MarkerId(o.track_id.value);
  }
  CorrespondenceResult groups;
  CorrespondenceOptions loose;
  loose.goal_distance_threshold_mm = 50;  // let the bad group through to the reconstructor
  MultiViewCorrespondence corr_loose(rig, loose);
  corr_loose.Compute(fs, predicted, &groups);
  ASSERT_EQ(groups.groups.size(), 3u);
  Reconstructor rec(rig, ReconstructorOptions{});
  ReconstructionResult r;
  rec.Reconstruct(fs, groups, &r);
  ASSERT_EQ(r.markers.size(), 3u);
  EXPECT_EQ(r.rejected_observations, 1);
  for (const Marker3d& m : r.markers) {
    const int k = static_cast<int>(m.id.value);
    EXPECT_LT((m.p_in_world - pts[k]).norm(), 0.3) << k;
    EXPECT_EQ(m.n_cameras, k == 1 ? 3 : 4);
    EXPECT_LT(m.residual_px, 0.5);
    EXPECT_GT(m.covariance.trace(), 0.0);
  }
  // Only cameras 2 and 3 for marker 1: nothing to out-vote the bad one.
  for (int c : {0, 1}) fs.cameras[c].observations.erase(fs.cameras[c].observations.begin() + 1);
  corr_loose.Compute(fs, predicted, &groups);
  rec.Reconstruct(fs, groups, &r);
  EXPECT_EQ(r.markers.size(), 2u);
  EXPECT_EQ(r.failed_groups, 1);
}

// Steady state: the same markers frame after frame; Process(FrameSet*, vector*) must not
// touch the heap once warmed up.
TEST(MarkerTracker3d, NoAllocationInTheSteadyState) {
  SyntheticRigOptions ro;
  ro.num_cameras = 8;
  ro.distance_mm = 2500;
  ro.focal_px = 1000;
  const Rig rig = MakeRingRig(ro);
  std::mt19937_64 rng(4);
  std::vector<int64_t> ids;
  for (int k = 0; k < 20; ++k) ids.push_back(k);
  std::vector<FrameSet> frames;
  for (int f = 0; f < 80; ++f) {
    std::vector<Eigen::Vector3d> pts;
    for (int k = 0; k < 20; ++k) {
      const double a = 0.05 * f + k;
      pts.push_back(Eigen::Vector3d(150.0 * (k % 5) - 300 + 30 * std::cos(a),
                                    150.0 * (k / 5) - 225 + 30 * std::sin(a), 20 * std::sin(a)));
    }
    frames.push_back(
        MakeSyntheticFrameSet(rig, pts, ids, f, f / 60.0, SyntheticObservationOptions{}, &rng));
  }
  MarkerTracker3d tracker(rig, MarkerTrackerOptions{});
  std::vector<Marker3d> out;
  for (int f = 0; f < 40; ++f) tracker.Process(&frames[f], &out);
  ASSERT_EQ(out.size(), 20u);
  const long before = g_allocations.load();
  ASSERT_GT(before, 0);  // the counter sees the warm-up
  for (int f = 40; f < 80; ++f) tracker.Process(&frames[f], &out);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(out.size(), 20u);
}

}  // namespace
}  // namespace ocelli
