#include "ocelli/recon/marker_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>

#include "ocelli/recon/triangulate.h"
#include "ocelli/sim/synthetic.h"
#include "ocelli/util/check.h"

namespace ocelli {
namespace {

constexpr double kFps = 60.0;

// Marker k at frame f: circles of radius 120 mm in tilted planes, 0.5 rev/s, phases
// spread so the markers never come closer than ~40 mm.
Eigen::Vector3d CirclePoint(int k, int f) {
  const double t = f / kFps;
  const double a = 2 * M_PI * (0.5 * t + k / 3.0);
  const Eigen::Vector3d c(0, 0, 40.0 * k - 40.0);
  return c + Eigen::Vector3d(120 * std::cos(a), 120 * std::sin(a), 30 * std::sin(a + k));
}

struct SequenceStats {
  int frames = 0;
  int marker_frames = 0;  // (truth marker, frame) pairs
  int found = 0;          // of which an output marker was within 5 mm
  int id_switches = 0;    // changes of the id given to a truth marker
  double sum_sq_error = 0;
  double sum_crb_trace = 0;
  double max_error = 0;
  std::map<int, std::map<int64_t, int>> ids_of_truth;  // truth -> id -> frames
};

// Runs the tracker over frames of truth positions; matches each truth marker to the
// nearest output marker within 5 mm.
template <typename TruthFn, typename HiddenFn, typename TrackIdFn>
SequenceStats RunSequence(const Rig& rig, MarkerTrackerOptions options, int n_markers, int n_frames,
                          TruthFn truth, HiddenFn hidden, TrackIdFn track_id, double noise_px,
                          uint64_t seed) {
  std::mt19937_64 rng(seed);
  MarkerTracker3d tracker(rig, options);
  const auto projectors = MakeProjectors(rig);
  std::vector<const CameraProjector*> views;
  for (const auto& p : projectors) views.push_back(&p);
  SequenceStats s;
  std::map<int, int64_t> last_id;
  SyntheticObservationOptions so;
  so.noise_px = noise_px;
  std::vector<Marker3d> out;
  for (int f = 0; f < n_frames; ++f) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<int64_t> tids;
    std::vector<std::vector<int>> hid;
    for (int k = 0; k < n_markers; ++k) {
      pts.push_back(truth(k, f));
      tids.push_back(track_id(k, f));
      hid.push_back(hidden(k, f));
    }
    FrameSet fs = MakeSyntheticFrameSet(rig, pts, tids, f, f / kFps, so, &rng, hid);
    tracker.Process(&fs, &out);
    ++s.frames;
    for (int k = 0; k < n_markers; ++k) {
      if (static_cast<int>(hid[k].size()) >= static_cast<int>(rig.cameras.size()) - 1) continue;
      ++s.marker_frames;
      const Marker3d* best = nullptr;
      for (const Marker3d& m : out) {
        if (m.predicted) continue;
        if (!best || (m.p_in_world - pts[k]).norm() < (best->p_in_world - pts[k]).norm()) best = &m;
      }
      if (!best || (best->p_in_world - pts[k]).norm() > 5.0) continue;
      ++s.found;
      const double e = (best->p_in_world - pts[k]).norm();
      s.sum_sq_error += e * e;
      s.max_error = std::max(s.max_error, e);
      std::vector<const CameraProjector*> seeing;
      for (int c = 0; c < static_cast<int>(rig.cameras.size()); ++c) {
        if (std::find(hid[k].begin(), hid[k].end(), c) == hid[k].end()) seeing.push_back(views[c]);
      }
      s.sum_crb_trace += PointCramerRaoBound(seeing, pts[k], noise_px)->trace();
      ++s.ids_of_truth[k][best->id.value];
      if (last_id.count(k) && last_id[k] != best->id.value) ++s.id_switches;
      last_id[k] = best->id.value;
    }
  }
  return s;
}

auto NoneHidden = [](int, int) { return std::vector<int>{}; };
auto SameTrackIds = [](int k, int) { return static_cast<int64_t>(k); };

TEST(MarkerTracker3d, StableIdsAndNoiseFloorOnAMovingSequence) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  const double noise = 0.2;
  const SequenceStats s = RunSequence(rig, MarkerTrackerOptions{}, 3, 240, CirclePoint, NoneHidden,
                                      SameTrackIds, noise, 1);
  const double rmse = std::sqrt(s.sum_sq_error / s.found);
  const double crb = std::sqrt(s.sum_crb_trace / s.found);
  std::printf(
      "3 markers x 240 frames: found %d/%d, RMSE %.4f mm (CRB %.4f mm), max %.3f mm, "
      "%d id switches\n",
      s.found, s.marker_frames, rmse, crb, s.max_error, s.id_switches);
  EXPECT_EQ(s.found, s.marker_frames);
  EXPECT_EQ(s.id_switches, 0);
  for (const auto& [k, ids] : s.ids_of_truth) EXPECT_EQ(ids.size(), 1u) << "marker " << k;
  // The noise floor: the Cramer-Rao bound of a single frame's triangulation.
  EXPECT_LT(rmse, 1.15 * crb);
  EXPECT_GT(rmse, 0.85 * crb);
}

TEST(MarkerTracker3d, SameInputSameOutputBitForBit) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  std::vector<std::vector<Marker3d>> runs[2];
  for (int run = 0; run < 2; ++run) {
    std::mt19937_64 rng(5);
    MarkerTracker3d tracker(rig, MarkerTrackerOptions{});
    for (int f = 0; f < 30; ++f) {
      std::vector<Eigen::Vector3d> pts;
      std::vector<int64_t> tids;
      for (int k = 0; k < 3; ++k) {
        pts.push_back(CirclePoint(k, f));
        tids.push_back(k);
      }
      runs[run].push_back(tracker.Process(
          MakeSyntheticFrameSet(rig, pts, tids, f, f / kFps, SyntheticObservationOptions{}, &rng)));
    }
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t f = 0; f < runs[0].size(); ++f) {
    ASSERT_EQ(runs[0][f].size(), runs[1][f].size());
    for (size_t i = 0; i < runs[0][f].size(); ++i) {
      EXPECT_EQ(runs[0][f][i].id, runs[1][f][i].id);
      EXPECT_EQ(std::memcmp(runs[0][f][i].p_in_world.data(), runs[1][f][i].p_in_world.data(),
                            3 * sizeof(double)),
                0);
    }
  }
}

// Marker 1 hidden from all 4 cameras for frames 60..69. Ground truth: it must come back
// with the id it had, whether its 2-D tracks survive the gap (ids flow back through the
// map) or restart with new 2-D track ids (reacquired near the prediction).
TEST(MarkerTracker3d, HiddenTenFramesKeepsItsId) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  auto hidden = [](int k, int f) {
    return (k == 1 && f >= 60 && f < 70) ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{};
  };
  for (bool new_2d_tracks : {false, true}) {
    auto track_id = [new_2d_tracks](int k, int f) {
      return static_cast<int64_t>(k + ((new_2d_tracks && f >= 70) ? 100 : 0));
    };
    MarkerTrackerOptions o;
    o.output_coasting = true;
    const SequenceStats s = RunSequence(rig, o, 3, 140, CirclePoint, hidden, track_id, 0.2, 2);
    std::printf("hidden 10 frames, %s 2-D tracks after: found %d/%d, %d id switches\n",
                new_2d_tracks ? "new" : "the same", s.found, s.marker_frames, s.id_switches);
    EXPECT_EQ(s.found, s.marker_frames);
    EXPECT_EQ(s.id_switches, 0);
    for (const auto& [k, ids] : s.ids_of_truth) EXPECT_EQ(ids.size(), 1u) << "marker " << k;
  }
}

// Marker 1 hidden from all cameras for 0.9 s (54 frames at 60 Hz), its 2-D tracks new
// after the gap, so only the 3-D re-acquisition near its prediction can give its id
// back. Ground truth: one id per marker. Coasting is in seconds (1 s), and the gate
// grows with the coasting prediction's covariance; with the coasting cut to 0.5 s the
// marker must come back under a new id, which shows the check can fail.
TEST(MarkerTracker3d, HiddenNineTenthsOfASecondKeepsItsId) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  auto hidden = [](int k, int f) {
    return (k == 1 && f >= 60 && f < 114) ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{};
  };
  auto track_id = [](int k, int f) { return static_cast<int64_t>(k + (f >= 114 ? 100 : 0)); };
  MarkerTrackerOptions o;
  const SequenceStats s = RunSequence(rig, o, 3, 200, CirclePoint, hidden, track_id, 0.2, 2);
  std::printf("hidden 0.9 s: found %d/%d, %d id switches\n", s.found, s.marker_frames,
              s.id_switches);
  EXPECT_EQ(s.id_switches, 0);
  for (const auto& [k, ids] : s.ids_of_truth) EXPECT_EQ(ids.size(), 1u) << "marker " << k;
  o.max_coast_s = 0.5;
  const SequenceStats short_coast =
      RunSequence(rig, o, 3, 200, CirclePoint, hidden, track_id, 0.2, 2);
  EXPECT_EQ(short_coast.ids_of_truth.at(1).size(), 2u);
}

// 12 markers on crossing straight paths through the centre (they pass within a few mm
// of each other mid-way), some cameras missing each marker now and then. The figures
// are reported; the checks are what a tracker must do at least.
TEST(MarkerTracker3d, TwelveCrossingMarkersCounted) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  auto path = [](int k, int f) {
    const double a = M_PI * k / 12.0;
    const Eigen::Vector3d dir(std::cos(a), std::sin(a), 0.3 * std::sin(3.0 * a));
    // 120 frames end to end (160 mm/s); k % 4 sets the height and k % 3 the time of
    // the crossing, so no two markers meet exactly.
    const double s = -160.0 + 320.0 * f / 120.0 + 15.0 * (k % 3);
    return Eigen::Vector3d(dir * s + Eigen::Vector3d(0, 0, 12.0 * (k % 4) - 18.0));
  };
  auto hidden = [](int k, int f) {
    if ((k * 7 + f) % 23 == 0) return std::vector<int>{(k + f) % 4};
    return std::vector<int>{};
  };
  const SequenceStats s =
      RunSequence(rig, MarkerTrackerOptions{}, 12, 120, path, hidden, SameTrackIds, 0.2, 3);
  const double rmse = std::sqrt(s.sum_sq_error / std::max(s.found, 1));
  std::printf(
      "12 crossing markers x 120 frames: found %d/%d (%.2f %%), RMSE %.4f mm, max %.3f mm, "
      "%d id switches\n",
      s.found, s.marker_frames, 100.0 * s.found / s.marker_frames, rmse, s.max_error,
      s.id_switches);
  EXPECT_GE(s.found, 0.97 * s.marker_frames);
  EXPECT_LE(s.id_switches, 2);
  EXPECT_LT(rmse, 0.5);
}

// The 2-D trackers make mistakes; ground truth: the synthetic 2-D track ids. From
// frame 30, (a) camera 1's 2-D track of marker 0 restarts with a new id, (b) camera 2's
// 2-D tracks of markers 1 and 2 swap ids for good. Within two frame sets every marker is
// triangulated from all 4 cameras again, with the ids it had.
TEST(MarkerTracker3d, RecoversFromRestartedAndSwappedTwoDTracks) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  std::mt19937_64 rng(21);
  MarkerTracker3d tracker(rig, MarkerTrackerOptions{});
  std::map<int, int64_t> id_of;
  std::vector<Marker3d> out;
  for (int f = 0; f < 60; ++f) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<int64_t> tids;
    for (int k = 0; k < 3; ++k) {
      pts.push_back(CirclePoint(k, f));
      tids.push_back(k);
    }
    FrameSet fs =
        MakeSyntheticFrameSet(rig, pts, tids, f, f / kFps, SyntheticObservationOptions{}, &rng);
    if (f >= 30) {
      for (auto& o : fs.cameras[1].observations) {
        if (o.track_id.value == 0) o.track_id = Track2dId(100);
      }
      for (auto& o : fs.cameras[2].observations) {
        if (o.track_id.value == 1 || o.track_id.value == 2)
          o.track_id = Track2dId(3 - o.track_id.value);
      }
    }
    tracker.Process(&fs, &out);
    ASSERT_EQ(out.size(), 3u) << "frame " << f;
    for (const Marker3d& m : out) {
      int k = 0;
      for (int j = 1; j < 3; ++j) {
        if ((pts[j] - m.p_in_world).norm() < (pts[k] - m.p_in_world).norm()) k = j;
      }
      EXPECT_LT((pts[k] - m.p_in_world).norm(), 2.0);
      if (f == 0) id_of[k] = m.id.value;
      EXPECT_EQ(m.id.value, id_of[k]) << "frame " << f;
      if (f < 30 || f >= 32) {
        EXPECT_EQ(m.n_cameras, 4) << "frame " << f << " marker " << k;
      }
    }
  }
}

// Marker 0's 2-D tracks all restart (new ids) at frame 30 while cameras 2 and 3 lose it
// for 20 frames: two cameras, no ids. Ground truth: the points. It keeps its id
// (anchored at its prediction) instead of waiting for a third camera as a new marker.
TEST(MarkerTracker3d, KeepsIdWithTwoCamerasAfterAllTwoDTracksRestart) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  auto hidden = [](int k, int f) {
    return (k == 0 && f >= 30 && f < 50) ? std::vector<int>{2, 3} : std::vector<int>{};
  };
  auto track_id = [](int k, int f) {
    return static_cast<int64_t>(k + ((k == 0 && f >= 30) ? 100 : 0));
  };
  const SequenceStats s =
      RunSequence(rig, MarkerTrackerOptions{}, 3, 80, CirclePoint, hidden, track_id, 0.2, 4);
  std::printf("2-D tracks restart, 2 cameras left: found %d/%d, %d id switches\n", s.found,
              s.marker_frames, s.id_switches);
  EXPECT_EQ(s.found, s.marker_frames);
  EXPECT_EQ(s.id_switches, 0);
  for (const auto& [k, ids] : s.ids_of_truth) EXPECT_EQ(ids.size(), 1u) << "marker " << k;
}

// 3 markers and 10 false detections per camera per frame set (ground truth: the
// markers). All markers found with stable ids; ghost markers (outputs farther than 5 mm
// from every truth) counted and bounded.
TEST(MarkerTracker3d, ClutterMakesFewGhosts) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  for (int confirm : {1, 2}) {
    std::mt19937_64 rng(31);
    MarkerTrackerOptions options;
    options.confirm_frames = confirm;
    MarkerTracker3d tracker(rig, options);
    SyntheticObservationOptions so;
    so.clutter_per_camera = 10;
    std::map<int, int64_t> id_of;
    int ghosts = 0, found = 0, switches = 0;
    std::vector<Marker3d> out;
    for (int f = 0; f < 200; ++f) {
      std::vector<Eigen::Vector3d> pts;
      std::vector<int64_t> tids;
      for (int k = 0; k < 3; ++k) {
        pts.push_back(CirclePoint(k, f));
        tids.push_back(k);
      }
      FrameSet fs = MakeSyntheticFrameSet(rig, pts, tids, f, f / kFps, so, &rng);
      tracker.Process(&fs, &out);
      for (const Marker3d& m : out) {
        int k = -1;
        for (int j = 0; j < 3; ++j) {
          if ((pts[j] - m.p_in_world).norm() < 5.0) k = j;
        }
        if (k < 0) {
          ++ghosts;
          continue;
        }
        ++found;
        if (id_of.count(k) && id_of[k] != m.id.value) ++switches;
        id_of[k] = m.id.value;
      }
    }
    std::printf(
        "3 markers + 10 clutter detections per camera, 200 frames, confirm_frames %d: "
        "found %d/600, %d ghost marker-frames, %d id switches\n",
        confirm, found, ghosts, switches);
    EXPECT_GE(found, 600 - 3 * (confirm - 1));  // the first frame set waits for confirmation
    EXPECT_EQ(switches, 0);
    EXPECT_LE(ghosts, confirm == 1 ? 20 : 2);  // < 0.1 per frame set; ~0 when confirmed
  }
}

TEST(MarkerTracker3d, AnnotatesMarkerIdsFromLearnedTracks) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  std::mt19937_64 rng(9);
  MarkerTracker3d tracker(rig, MarkerTrackerOptions{});
  std::vector<Eigen::Vector3d> pts = {CirclePoint(0, 0), CirclePoint(1, 0)};
  std::vector<int64_t> tids = {40, 41};
  const auto out = tracker.Process(
      MakeSyntheticFrameSet(rig, pts, tids, 0, 0.0, SyntheticObservationOptions{}, &rng));
  ASSERT_EQ(out.size(), 2u);
  FrameSet next =
      MakeSyntheticFrameSet(rig, pts, tids, 1, 1 / kFps, SyntheticObservationOptions{}, &rng);
  tracker.AnnotateMarkerIds(&next);
  std::map<int64_t, int64_t> id_of_track;
  for (const auto& co : next.cameras) {
    for (const auto& o : co.observations) {
      ASSERT_TRUE(o.marker_id.valid());
      if (id_of_track.count(o.track_id.value)) {
        EXPECT_EQ(id_of_track[o.track_id.value], o.marker_id.value);
      }
      id_of_track[o.track_id.value] = o.marker_id.value;
    }
  }
  EXPECT_NE(id_of_track[40], id_of_track[41]);
}

// A marker unseen past max_coast_s ends; its 2-D tracks must not carry its id any more
// (an ended id on an observation would name a marker that no longer exists), while the
// marker still seen keeps annotating its own.
TEST(MarkerTracker3d, AnEndedMarkersTwoDTracksAreNotAnnotated) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  std::mt19937_64 rng(9);
  MarkerTrackerOptions options;
  options.max_coast_s = 0.25;
  MarkerTracker3d tracker(rig, options);
  const std::vector<int64_t> both = {40, 41}, first = {40};
  std::vector<Marker3d> out;
  using Points = std::vector<Eigen::Vector3d>;
  FrameSet fs = MakeSyntheticFrameSet(rig, Points{CirclePoint(0, 0), CirclePoint(1, 0)}, both, 0,
                                      0.0, SyntheticObservationOptions{}, &rng);
  tracker.Process(&fs, &out);
  ASSERT_EQ(out.size(), 2u);
  // Marker 1 leaves for 30 frames (0.5 s, twice max_coast_s); marker 0 stays.
  int f = 1;
  for (; f <= 30; ++f) {
    fs = MakeSyntheticFrameSet(rig, Points{CirclePoint(0, f)}, first, f, f / kFps,
                               SyntheticObservationOptions{}, &rng);
    tracker.Process(&fs, &out);
  }
  ASSERT_EQ(out.size(), 1u) << "marker 1 should have ended";
  const int64_t kept = out[0].id.value;
  FrameSet next = MakeSyntheticFrameSet(rig, Points{CirclePoint(0, f), CirclePoint(1, f)}, both, f,
                                        f / kFps, SyntheticObservationOptions{}, &rng);
  tracker.AnnotateMarkerIds(&next);
  int annotated_kept = 0, annotated_ended = 0;
  for (const auto& co : next.cameras) {
    for (const auto& o : co.observations) {
      if (o.track_id.value == 40) {
        EXPECT_EQ(o.marker_id.value, kept);
        ++annotated_kept;
      } else {
        EXPECT_FALSE(o.marker_id.valid()) << "track 41 carries ended marker " << o.marker_id;
        annotated_ended += o.marker_id.valid() ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(annotated_kept, static_cast<int>(rig.cameras.size()));
  EXPECT_EQ(annotated_ended, 0);
}

TEST(MarkerTracker3d, OptionsValidate) {
  MarkerTrackerOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.correspondence.c_mm = -1;
  EXPECT_NE(o.Validate().find("correspondence: c_mm"), std::string::npos);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  EXPECT_THROW({ MarkerTracker3d t(rig, o); }, CheckError);
}

// The detection noise is found from the residuals: detections scattered by 1.5 px while
// the options assume 0.3 px. Truth: the noise the observations were drawn with; the
// estimate of 400 frame sets x 3 markers x 5 degrees of freedom is within 10 %. The
// markers are kept from the first frames on (the estimate widens the gates), and a
// scene noisier than assumed only ever widens them: quieter detections keep 0.3 px.
TEST(MarkerTracker3d, EstimatesTheDetectionNoiseOnline) {
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  MarkerTrackerOptions options;
  ASSERT_EQ(options.reconstruction.triangulation.sigma_px, 0.3);
  for (const double noise : {1.5, 0.1}) {
    std::mt19937_64 rng(11);
    MarkerTracker3d tracker(rig, options);
    SyntheticObservationOptions so;
    so.noise_px = noise;
    std::vector<Marker3d> out;
    int found = 0, total = 0;
    for (int f = 0; f < 400; ++f) {
      std::vector<Eigen::Vector3d> pts;
      std::vector<int64_t> tids;
      for (int k = 0; k < 3; ++k) {
        pts.push_back(CirclePoint(k, f));
        tids.push_back(k);
      }
      FrameSet fs = MakeSyntheticFrameSet(rig, pts, tids, f, f / kFps, so, &rng);
      tracker.Process(&fs, &out);
      if (f < 10) continue;
      total += 3;
      found += static_cast<int>(out.size());
    }
    EXPECT_EQ(found, total) << "noise " << noise;
    if (noise > 0.3) {
      EXPECT_NEAR(tracker.estimated_noise_sigma_px(), noise, 0.1 * noise);
      EXPECT_NEAR(tracker.noise_sigma_px(), noise, 0.1 * noise);
    } else {
      EXPECT_NEAR(tracker.estimated_noise_sigma_px(), noise, 0.3 * noise);
      EXPECT_EQ(tracker.noise_sigma_px(), 0.3);
    }
  }
  options.estimate_noise = false;
  MarkerTracker3d fixed(rig, options);
  EXPECT_EQ(fixed.noise_sigma_px(), 0.3);
}

}  // namespace
}  // namespace ocelli
