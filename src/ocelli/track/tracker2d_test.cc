#include "ocelli/track/tracker2d.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <set>

#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// A synthetic marker in the image: p(t) = c + v (t - t0) + a (t - t0)^2 / 2 (px, s).
struct Path {
  Eigen::Vector2d c, v, a;
  double t0;
  Eigen::Vector2d At(double t) const { return c + v * (t - t0) + 0.5 * a * (t - t0) * (t - t0); }
};

struct SwitchCount {
  int switches = 0;        // a marker's track id changed between two of its detections
  int tracks_started = 0;  // distinct track ids seen
};

// Runs a tracker over `frames` frames at `rate_hz`; every marker is detected with
// N(0, noise_px) noise unless dropped (probability drop), detections are shuffled. The
// truth of each detection is known, so ID switches are counted exactly.
SwitchCount RunScene(Tracker2d& tracker, const std::vector<Path>& paths, int frames, double rate_hz,
                     double noise_px, double drop, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Track2dId> last(paths.size());
  std::vector<int64_t> seen;
  SwitchCount count;
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate_hz;
    std::vector<Detection> detections;
    std::vector<int> truth;
    for (size_t m = 0; m < paths.size(); ++m) {
      if (unit(rng) < drop) continue;
      Detection d;
      d.uv_px = paths[m].At(t) + DrawVector2(noise, rng);
      d.radius_px = 6;
      detections.push_back(d);
      truth.push_back(static_cast<int>(m));
    }
    std::vector<int> perm(detections.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<Detection> shuffled;
    for (int k : perm) shuffled.push_back(detections[k]);
    const std::vector<Observation2d> obs = tracker.Update(shuffled, t);
    EXPECT_EQ(obs.size(), shuffled.size());
    for (size_t k = 0; k < obs.size(); ++k) {
      const int m = truth[perm[k]];
      const Track2dId id = obs[k].track_id;
      EXPECT_TRUE(id.valid());
      if (last[m].valid() && id != last[m]) ++count.switches;
      last[m] = id;
      if (std::find(seen.begin(), seen.end(), id.value) == seen.end()) seen.push_back(id.value);
    }
  }
  count.tracks_started = static_cast<int>(seen.size());
  return count;
}

double MinSeparation(const std::vector<Path>& paths, double duration_s) {
  double best = 1e300;
  for (double t = 0; t <= duration_s; t += 1e-3) {
    for (size_t a = 0; a < paths.size(); ++a) {
      for (size_t b = a + 1; b < paths.size(); ++b) {
        best = std::min(best, (paths[a].At(t) - paths[b].At(t)).norm());
      }
    }
  }
  return best;
}

// Truth: two markers on perpendicular lines through (320, 240), 200 px/s (6.7 px per
// frame at 30 Hz), the second 0.06 s later, so they are never closer than ~8 px
// (less than 1.5 frames of motion). Both trackers keep both ids: 0 switches, 2 tracks.
TEST(Tracker2d, TwoMarkersCrossingKeepTheirIds) {
  const std::vector<Path> paths = {
      {{320, 240}, {200, 0}, {0, 0}, 1.5},
      {{320, 240}, {0, 200}, {0, 0}, 1.56},
  };
  const double sep = MinSeparation(paths, 3.0);
  ASSERT_GT(sep, 8.0);
  for (AssociationMethod method : {AssociationMethod::kExact, AssociationMethod::kPapersSearch}) {
    Tracker2dOptions options;
    options.method = method;
    Tracker2d tracker(options);
    const SwitchCount c = RunScene(tracker, paths, 90, 30.0, 0.3, 0.0, 1);
    EXPECT_EQ(c.switches, 0) << AssociationMethodName(method);
    EXPECT_EQ(c.tracks_started, 2) << AssociationMethodName(method);
  }
  // The counter itself: a fixed gate (no statistical widening) smaller than one frame of
  // motion (6.7 px) cannot follow anything, so every frame starts new tracks and every
  // marker switches ids.
  Tracker2dOptions blind;
  blind.association.d_max = 3;
  blind.gate_sigmas = 0;
  blind.turn_gate_factor = 0;
  Tracker2d tracker(blind);
  const SwitchCount c = RunScene(tracker, paths, 90, 30.0, 0.3, 0.0, 1);
  EXPECT_GT(c.switches, 100);
  EXPECT_GT(c.tracks_started, 100);
}

// Truth: a ball thrown across the image at 1250 px/s (50 px per frame at 25 Hz) under
// gravity 2000 px/s^2, bouncing on a floor at v = 400 px with restitution 0.8, detected
// with N(0, 2 px) noise (the configured measurement noise). One ball, so one track id for
// the whole flight, bounces included: the gate follows the track's predicted covariance
// (wide while it has one or two points) and its speed (a bounce reverses it). The same
// scene with the fixed 25 px gate loses the ball: the counter can fail.
TEST(Tracker2d, FastBouncingBallKeepsOneTrack) {
  std::vector<Eigen::Vector2d> positions;
  {
    double x = 20, y = 100, vx = 1250, vy = 0;
    const double g = 2000, floor_y = 400, h = 1e-5, frame = 0.04;
    double next = 0;
    for (double t = 0; t < 1.0 + 1e-9; t += h) {
      if (t >= next - 1e-12) {
        positions.emplace_back(x, y);
        next += frame;
      }
      vy += g * h;
      x += vx * h;
      y += vy * h;
      if (y > floor_y && vy > 0) {
        y = 2 * floor_y - y;
        vy = -0.8 * vy;
      }
    }
  }
  auto tracks_used = [&](const Tracker2dOptions& options) {
    Tracker2d tracker(options);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> noise(0.0, 2.0);
    std::set<int64_t> ids;
    for (size_t k = 0; k < positions.size(); ++k) {
      Detection d;
      d.uv_px = positions[k] + DrawVector2(noise, rng);
      d.radius_px = 4;
      const std::vector<Observation2d> obs = tracker.Update({d}, k * 0.04);
      ids.insert(obs[0].track_id.value);
    }
    return ids.size();
  };
  Tracker2dOptions options;
  options.motion.measurement_std = 2.0;
  EXPECT_EQ(tracks_used(options), 1u);
  Tracker2dOptions fixed = options;
  fixed.gate_sigmas = 0;
  fixed.turn_gate_factor = 0;
  EXPECT_GT(tracks_used(fixed), 1u);
}

// Truth: 20 scenes of 8 markers on parabolic paths all crossing the image centre at
// random times (speeds 100..250 px/s, accelerations up to 150 px/s^2, 30 Hz, 4 s,
// 0.3 px noise, 3 % dropped detections), each scene drawn until every pair stays more
// than 12 px apart (well-separated crossings: about two frames of motion).
TEST(Tracker2d, ManyWellSeparatedCrossingsHaveNoIdSwitches) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int scenes = 0, attempts = 0, papers_switches = 0;
  while (scenes < 20) {
    ++attempts;
    ASSERT_LT(attempts, 20000) << "cannot draw separated scenes";
    std::vector<Path> paths;
    for (int m = 0; m < 8; ++m) {
      const double angle = 2 * M_PI * unit(rng);
      const double speed = 100 + 150 * unit(rng);
      const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
      const Eigen::Vector2d normal(-dir.y(), dir.x());
      paths.push_back(
          {{320, 240}, speed * dir, 150 * (2 * unit(rng) - 1) * normal, 0.5 + 3.0 * unit(rng)});
    }
    if (MinSeparation(paths, 4.0) < 12.0) continue;
    ++scenes;
    Tracker2d exact(Tracker2dOptions{});
    const SwitchCount c = RunScene(exact, paths, 120, 30.0, 0.3, 0.03, 1000 + scenes);
    EXPECT_EQ(c.switches, 0) << "scene " << scenes;
    EXPECT_EQ(c.tracks_started, 8) << "scene " << scenes;
    Tracker2dOptions papers_options;
    papers_options.method = AssociationMethod::kPapersSearch;
    Tracker2d papers(papers_options);
    papers_switches += RunScene(papers, paths, 120, 30.0, 0.3, 0.03, 1000 + scenes).switches;
  }
  std::printf(
      "20 scenes x 8 crossing markers (drawn from %d): exact 0 switches asserted, "
      "papers' search (max_goals 10) %d switches\n",
      attempts, papers_switches);
}

// Truth: one marker at constant velocity, hidden for 4 frames (<= k = 5: coasts and
// keeps its id), later hidden for 7 frames (> k: deleted, comes back with a new id).
TEST(Tracker2d, CoastsForKFramesThenDeletes) {
  Tracker2dOptions options;
  options.max_coast_frames = 5;
  Tracker2d tracker(options);
  const Path path{{100, 100}, {90, 30}, {0, 0}, 0};
  std::vector<Track2dId> ids;
  for (int f = 0; f < 60; ++f) {
    const double t = f / 30.0;
    const bool hidden = (f >= 20 && f < 24) || (f >= 40 && f < 47);
    std::vector<Detection> detections;
    if (!hidden) {
      Detection d;
      d.uv_px = path.At(t);
      detections.push_back(d);
    }
    const auto obs = tracker.Update(detections, t);
    if (!hidden) {
      ASSERT_EQ(obs.size(), 1u);
      ids.push_back(obs[0].track_id);
    }
    if (f == 22) {
      ASSERT_EQ(tracker.tracks().size(), 1u);
      EXPECT_EQ(tracker.tracks()[0].consecutive_misses, 3);
    }
    if (f == 46) {
      EXPECT_TRUE(tracker.tracks().empty());
    }
  }
  // Frames 0..19 and 24..39 share one id, 47..59 have another.
  EXPECT_EQ(ids.front(), ids[19]);
  EXPECT_EQ(ids[19], ids[20]);  // first detection after the 4-frame gap
  EXPECT_EQ(ids[20], ids[35]);  // last before the 7-frame gap
  EXPECT_NE(ids[36], ids[35]);
  EXPECT_EQ(ids[36].value, ids[35].value + 1);
  EXPECT_EQ(ids[36], ids.back());
}

// The 3-D slot: a marker id set on a track appears on every later observation of it.
TEST(Tracker2d, MarkerIdSlot) {
  Tracker2d tracker(Tracker2dOptions{});
  Detection a, b;
  a.uv_px = {100, 100};
  b.uv_px = {300, 200};
  auto obs = tracker.Update({a, b}, 0.0);
  ASSERT_EQ(obs.size(), 2u);
  EXPECT_FALSE(obs[0].marker_id.valid());
  EXPECT_TRUE(tracker.SetMarkerId(obs[1].track_id, MarkerId(7)));
  EXPECT_FALSE(tracker.SetMarkerId(Track2dId(12345), MarkerId(8)));
  a.uv_px += Eigen::Vector2d(2, 1);
  b.uv_px += Eigen::Vector2d(-1, 2);
  const Track2dId ta = obs[0].track_id, tb = obs[1].track_id;
  obs = tracker.Update({b, a}, 1.0 / 30);
  EXPECT_EQ(obs[0].track_id, tb);
  EXPECT_EQ(obs[0].marker_id, MarkerId(7));
  EXPECT_EQ(obs[1].track_id, ta);
  EXPECT_FALSE(obs[1].marker_id.valid());
  const auto states = tracker.tracks();
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[1].marker_id, MarkerId(7));
  EXPECT_EQ(states[1].hits, 2);
  EXPECT_NEAR((states[1].position_px - b.uv_px).norm(), 0.0, 1.5);
}

TEST(Tracker2d, MergedDetectionsDoNotCorruptTracks) {
  // Two markers meet, for 3 frames the detector reports one merged blob between them;
  // after they separate each keeps its id (truth: constant velocities, 0.3 px noise).
  const std::vector<Path> paths = {{{320, 240}, {150, 0}, {0, 0}, 1.0},
                                   {{320, 246}, {-150, 0}, {0, 0}, 1.0}};
  Tracker2d tracker(Tracker2dOptions{});
  std::vector<Track2dId> last(2);
  int switches = 0;
  for (int f = 0; f < 60; ++f) {
    const double t = f / 30.0;
    std::vector<Detection> detections;
    std::vector<int> truth;
    if (f >= 29 && f <= 31) {
      Detection d;
      d.uv_px = 0.5 * (paths[0].At(t) + paths[1].At(t));
      d.merged = true;
      detections.push_back(d);
      truth.push_back(-1);
    } else {
      for (int m = 0; m < 2; ++m) {
        Detection d;
        d.uv_px = paths[m].At(t);
        detections.push_back(d);
        truth.push_back(m);
      }
    }
    const auto obs = tracker.Update(detections, t);
    for (size_t k = 0; k < obs.size(); ++k) {
      if (truth[k] < 0) continue;
      if (last[truth[k]].valid() && obs[k].track_id != last[truth[k]]) ++switches;
      last[truth[k]] = obs[k].track_id;
    }
  }
  EXPECT_EQ(switches, 0);
  EXPECT_EQ(tracker.tracks().size(), 2u);
}

TEST(Tracker2d, RejectsBadOptionsAndBackwardTime) {
  Tracker2dOptions options;
  EXPECT_EQ(options.Validate(), "");
  options.max_coast_frames = -1;
  EXPECT_NE(options.Validate().find("max_coast_frames"), std::string::npos);
  EXPECT_THROW(Tracker2d{options}, CheckError);
  options = {};
  options.association.C = -1;
  EXPECT_NE(options.Validate().find("association"), std::string::npos);
  Tracker2d tracker(Tracker2dOptions{});
  tracker.Update({}, 1.0);
  EXPECT_THROW(tracker.Update({}, 0.5), CheckError);
}

}  // namespace
}  // namespace ocelli
