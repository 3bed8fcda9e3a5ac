#include "ocelli/bodies/body_tracker.h"

#include <gtest/gtest.h>

#include <random>

#include "ocelli/sim/scenario.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180;

std::vector<BodyDefinition> TwoBodies() {
  return {{"wand", {{0, 0, 0}, {120, 0, 0}, {40, 60, 0}, {75, -25, 30}}, 0.5},
          {"drone", {{0, 0, 0}, {150, 0, 0}, {30, 90, 0}, {100, 40, 50}, {60, -40, 20}}, 0.5}};
}

// The truth of a synthetic frame set: points exactly where the poses put the markers
// (plus loose markers), each seen by every camera of the papers' rig with Gaussian pixel
// noise; the 3-D points carry that noise as a small offset and covariance.
struct Synth {
  std::vector<Marker3d> markers;
  FrameSet frame_set;
};

Synth Make(const Rig& rig, const std::vector<BodyDefinition>& bodies,
           const std::vector<Rigid3d>& poses, const std::vector<std::vector<bool>>& hidden,
           const std::vector<Eigen::Vector3d>& loose, double point_sd_mm, double sigma_px,
           std::mt19937_64* rng) {
  Synth s;
  std::normal_distribution<double> n01(0, 1);
  int64_t id = 0;
  auto add = [&](const Eigen::Vector3d& p) {
    Marker3d m;
    m.id = MarkerId(id++);
    m.p_in_world = p + point_sd_mm * DrawVector3(n01, *rng);
    m.covariance = point_sd_mm * point_sd_mm * Eigen::Matrix3d::Identity();
    m.n_cameras = 4;
    s.markers.push_back(m);
  };
  for (size_t b = 0; b < bodies.size(); ++b) {
    for (size_t k = 0; k < bodies[b].markers_mm.size(); ++k) {
      if (!hidden.empty() && hidden[b][k]) continue;
      add(poses[b] * bodies[b].markers_mm[k]);
    }
  }
  for (const Eigen::Vector3d& p : loose) add(p);
  // 2-D: the exact projection of the true point (not the noisy one) plus pixel noise.
  std::vector<Eigen::Vector3d> truth;
  for (size_t b = 0; b < bodies.size(); ++b)
    for (size_t k = 0; k < bodies[b].markers_mm.size(); ++k)
      if (hidden.empty() || !hidden[b][k]) truth.push_back(poses[b] * bodies[b].markers_mm[k]);
  for (const Eigen::Vector3d& p : loose) truth.push_back(p);
  for (const Camera& cam : rig.cameras) {
    CameraObservations co;
    co.camera_id = cam.camera_id;
    for (size_t i = 0; i < truth.size(); ++i) {
      Observation2d o;
      o.uv_px = *cam.ImgFromWorld(truth[i]) + sigma_px * DrawVector2(n01, *rng);
      o.marker_id = s.markers[i].id;
      co.observations.push_back(o);
    }
    s.frame_set.cameras.push_back(co);
  }
  return s;
}

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a * b.conjugate()).angle() / kDeg;
}

// e^T C^-1 e of the pose error (rotation about world axes, then translation): 6 on
// average when the covariance is right.
double Nees(const BodyPose& pose, const Rigid3d& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() =
      Eigen::AngleAxisd(truth.rotation * pose.world_from_body_rotation.conjugate()).angle() *
      Eigen::AngleAxisd(truth.rotation * pose.world_from_body_rotation.conjugate()).axis();
  e.tail<3>() = truth.translation - pose.world_from_body_translation;
  return e.dot(pose.covariance.ldlt().solve(e));
}

Rigid3d PoseAt(int body, double t) {
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(0.8 * t + body, Eigen::Vector3d(1, body, 2).normalized()));
  return Rigid3d(q, Eigen::Vector3d(100 * std::sin(t + body), 80 * std::cos(1.3 * t), 40 * body));
}

TEST(BodyTrackerTest, FindsBodiesAmongLooseMarkersWithSubTenthMillimetrePoses) {
  const Rig rig = PaperRig();
  const auto bodies = TwoBodies();
  BodyTrackerOptions options;
  options.sigma_px = 0.1;
  BodyTracker tracker(rig, bodies, options);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-200, 200);
  std::vector<Eigen::Vector3d> loose;
  for (int i = 0; i < 30; ++i)
    loose.push_back(DrawVector3(u, rng).cwiseProduct(Eigen::Vector3d(1, 1, 0.5)));
  double se_p = 0, se_r = 0, nees = 0;
  int n = 0;
  for (int f = 0; f < 30; ++f) {
    const double t = f / 30.0;
    const std::vector<Rigid3d> poses = {PoseAt(0, t), PoseAt(1, t)};
    Synth s = Make(rig, bodies, poses, {}, loose, 0.05, 0.1, &rng);
    const auto& out = tracker.Process(s.frame_set, t, &s.markers);
    ASSERT_EQ(out.size(), 2u) << "frame " << f;
    for (int b = 0; b < 2; ++b) {
      EXPECT_EQ(out[b].name, bodies[b].name);
      EXPECT_FALSE(out[b].predicted);
      EXPECT_EQ(out[b].n_markers, static_cast<int>(bodies[b].markers_mm.size()));
      se_p += (out[b].world_from_body_translation - poses[b].translation).squaredNorm();
      const double a = AngleDeg(out[b].world_from_body_rotation, poses[b].rotation);
      se_r += a * a;
      nees += Nees(out[b], poses[b]);
      ++n;
      // The covariance is positive and the error is within a few of its sigmas.
      EXPECT_GT(out[b].covariance(3, 3), 0);
      for (size_t k = 0; k < out[b].marker_ids.size(); ++k)
        EXPECT_EQ(out[b].marker_ids[k], tracker.BodyMarkerId(b, static_cast<int>(k)));
    }
    // The body markers were renamed; the first 4 points are the wand's.
    EXPECT_EQ(s.markers[0].id, MarkerId(1'000'000));
    EXPECT_EQ(s.markers[4].id, MarkerId(1'001'000));
    EXPECT_EQ(s.markers[9].id, MarkerId(9));  // a loose marker keeps its id
  }
  // 0.1 px noise at ~1200 px focal length and 1.2 m: ~0.1 mm per observation, 16-20
  // observations per body: a few hundredths of a mm and of a degree.
  EXPECT_LT(std::sqrt(se_p / n), 0.1);
  EXPECT_LT(std::sqrt(se_r / n), 0.1);
  // The covariance describes the error (6 degrees of freedom: mean 6).
  EXPECT_GT(nees / n, 3.0);
  EXPECT_LT(nees / n, 12.0);
}

TEST(BodyTrackerTest, KeepsThePoseWithAMarkerHiddenAndPredictsThroughAGap) {
  const Rig rig = PaperRig();
  const auto bodies = TwoBodies();
  BodyTrackerOptions options;
  options.sigma_px = 0.1;
  BodyTracker tracker(rig, bodies, options);
  std::mt19937_64 rng(11);
  double se_p = 0, se_r = 0;
  for (int f = 0; f < 40; ++f) {
    const double t = f / 100.0;
    const std::vector<Rigid3d> poses = {PoseAt(0, t), PoseAt(1, t)};
    std::vector<std::vector<bool>> hidden = {std::vector<bool>(4, false),
                                             std::vector<bool>(5, false)};
    hidden[0][f % 4] = true;             // one of the wand's 4 markers hidden at a time
    const bool gap = f >= 20 && f < 23;  // the drone all hidden for 3 frame sets
    if (gap) hidden[1].assign(5, true);
    Synth s = Make(rig, bodies, poses, hidden, {}, 0.05, 0.1, &rng);
    const auto& out = tracker.Process(s.frame_set, t, &s.markers);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0].n_markers, 3);
    se_p += (out[0].world_from_body_translation - poses[0].translation).squaredNorm();
    const double a = AngleDeg(out[0].world_from_body_rotation, poses[0].rotation);
    se_r += a * a;
    // Never far: 5 sigma of the covariance.
    EXPECT_LT(Nees(out[0], poses[0]), 40) << f;
    EXPECT_EQ(out[1].predicted, gap) << f;
    // Constant-velocity prediction over 30 ms of a smooth motion: within a few mm.
    EXPECT_LT((out[1].world_from_body_translation - poses[1].translation).norm(), gap ? 5.0 : 0.2)
        << f;
  }
  // 3 markers of 12 observations: a little worse than all 4.
  EXPECT_LT(std::sqrt(se_p / 40), 0.15);
  EXPECT_LT(std::sqrt(se_r / 40), 0.15);
}

TEST(BodyTrackerTest, ColdIdentificationWithoutIdsOrTwoDObservations) {
  const Rig rig = PaperRig();
  const auto bodies = TwoBodies();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-300, 300);
  for (int trial = 0; trial < 20; ++trial) {
    BodyTracker tracker(rig, bodies, {});  // no prior
    std::vector<Eigen::Vector3d> loose;
    for (int i = 0; i < 100; ++i) loose.push_back(DrawVector3(u, rng));
    const std::vector<Rigid3d> poses = {PoseAt(0, trial), PoseAt(1, trial)};
    Synth s = Make(rig, bodies, poses, {}, loose, 0.05, 0.1, &rng);
    s.frame_set.cameras.clear();
    // Shuffle the points so their order says nothing.
    std::shuffle(s.markers.begin(), s.markers.end(), rng);
    const auto& out = tracker.Process(s.frame_set, 0, &s.markers);
    ASSERT_EQ(out.size(), 2u) << trial;
    for (int b = 0; b < 2; ++b) {
      EXPECT_LT((out[b].world_from_body_translation - poses[b].translation).norm(), 0.3) << trial;
      EXPECT_LT(AngleDeg(out[b].world_from_body_rotation, poses[b].rotation), 0.3) << trial;
    }
  }
}

// A body not seen yet is searched for every search_interval_s (0.1 s), not every frame
// set: the drone that appears at 30 ms is found in the search at 100 ms.
TEST(BodyTrackerTest, AnAbsentBodyIsSearchedForAtTheSearchInterval) {
  const Rig rig = PaperRig();
  const auto bodies = TwoBodies();
  BodyTracker tracker(rig, bodies, {});
  std::mt19937_64 rng(5);
  for (int f = 0; f < 15; ++f) {
    const double t = f / 100.0;
    const std::vector<Rigid3d> poses = {PoseAt(0, t), PoseAt(1, t)};
    std::vector<std::vector<bool>> hidden = {std::vector<bool>(4, false),
                                             std::vector<bool>(5, f < 3)};
    Synth s = Make(rig, bodies, poses, hidden, {}, 0.05, 0.1, &rng);
    const auto& out = tracker.Process(s.frame_set, t, &s.markers);
    ASSERT_EQ(out.size(), f < 10 ? 1u : 2u) << f;
    EXPECT_EQ(out[0].name, "wand");
    if (f >= 10) {
      EXPECT_EQ(out[1].name, "drone");
      EXPECT_FALSE(out[1].predicted);
    }
  }
}

}  // namespace
}  // namespace ocelli
