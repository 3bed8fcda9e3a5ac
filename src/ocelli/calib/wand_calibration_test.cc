// Wand calibration and the world frame on the simulator's room (room-wand-8,
// room-wand2-8, room-lframe-8): the projected marker centres of the truth
// (Scenario::Truth2d) with Gaussian noise of 0.02 px per axis (seed 7) stand in for the
// detector; the calibrated rig, moved into the world by the L-frame, is compared with
// the simulator's rig.
#include "ocelli/calib/wand_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "ocelli/calib/wand_coverage_plot.h"
#include "ocelli/calib/world_frame.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Twice the detector's error on the rendered room frames (0.010 px per axis, fast detector vs
// truth_2d.csv, docs/calibration.md).
constexpr double kNoisePx = 0.02;

// Visible markers of frame k per camera, with noise.
std::vector<std::vector<Eigen::Vector2d>> Blobs(const Scenario& s, int k, std::mt19937_64* rng) {
  std::normal_distribution<double> noise(0, kNoisePx);
  std::vector<std::vector<Eigen::Vector2d>> blobs(s.rig.cameras.size());
  for (const SphereTruth2d& t : s.Truth2d(k)) {
    if (!t.visibility.visible || !t.uv_px) continue;
    const int c = s.rig.IndexOf(t.camera);
    blobs[c].push_back(*t.uv_px + DrawVector2(noise, *rng));
  }
  return blobs;
}

std::vector<WandObservation> WandObservations(const Scenario& s, int step, std::mt19937_64* rng) {
  std::vector<WandObservation> obs;
  for (int k = 0; k < s.NumFrames(); k += step) {
    const auto blobs = Blobs(s, k, rng);
    for (size_t c = 0; c < blobs.size(); ++c) {
      if (!blobs[c].empty()) obs.push_back({k, static_cast<int>(c), blobs[c]});
    }
  }
  return obs;
}

// The floor L-frame in the world it defines (room-lframe-8 lays it out so).
std::vector<Eigen::Vector3d> LFrameTruth() { return LFrameSpec().markers_mm; }

struct RigError {
  double worst_mm = 0, worst_deg = 0;
};

// `calibrated` moved into the world by the L-frame (its markers triangulated in each
// frame of room-lframe-8, labelled, averaged), against the simulator's rig `truth`.
RigError CompareInTheWorld(const Rig& calibrated, const Rig& truth, std::mt19937_64* rng) {
  Result<Scenario> lframe = BuiltinScenario("room-lframe-8");
  OCELLI_CHECK(lframe.ok());
  const std::vector<Eigen::Vector3d> model = LFrameTruth();
  std::vector<Eigen::Vector3d> sum(model.size(), Eigen::Vector3d::Zero());
  int n = 0;
  for (int k = 0; k < lframe->NumFrames(); ++k) {
    const std::vector<Eigen::Vector3d> pts = TriangulateBlobs(calibrated, Blobs(*lframe, k, rng));
    Result<PointAlignment> a = AlignUnlabelled(pts, model);
    EXPECT_TRUE(a.ok()) << a.status().message();
    if (!a.ok()) return {1e9, 1e9};
    for (size_t m = 0; m < model.size(); ++m) sum[m] += pts[a->source_of_target[m]];
    ++n;
  }
  for (Eigen::Vector3d& p : sum) p /= n;
  Result<PointAlignment> world = AlignPoints(sum, model);
  EXPECT_TRUE(world.ok());
  if (!world.ok()) return {1e9, 1e9};
  std::printf("L-frame: %d frames, fit rms %.4f mm\n", n, world->rms_mm);
  const Rig rig = TransformRig(calibrated, world->target_from_source, "L-frame");
  RigError e;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& got = rig.cameras[c];
    const Camera& want = truth.cameras[c];
    const double d_mm = (got.CenterInWorld() - want.CenterInWorld()).norm();
    const double d_deg =
        got.cam_from_world.rotation.angularDistance(want.cam_from_world.rotation) * 180 / M_PI;
    std::printf("camera %zu: centre off by %.4f mm, orientation by %.5f deg\n", c, d_mm, d_deg);
    e.worst_mm = std::max(e.worst_mm, d_mm);
    e.worst_deg = std::max(e.worst_deg, d_deg);
  }
  return e;
}

TEST(WandCalibration, OrdersTheWandsMarkers) {
  const Rig rig = RoomRig();
  WandCalibrationOptions o;
  const Camera& cam = rig.cameras[0];
  const Eigen::Vector3d a(0, 0, 1000), d = Eigen::Vector3d(1, 0.3, 0.2).normalized();
  std::vector<Eigen::Vector2d> px;
  for (int k : {2, 0, 1}) px.push_back(*cam.ImgFromWorld(a + o.offsets_mm[k] * d));
  std::array<Eigen::Vector2d, 3> ordered;
  ASSERT_TRUE(OrderWandBlobs(cam, o, px, &ordered));
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT((ordered[k] - *cam.ImgFromWorld(a + o.offsets_mm[k] * d)).norm(), 1e-9) << k;
  }
  // Not on a line: not a wand.
  px[1] += Eigen::Vector2d(0, 20);
  EXPECT_FALSE(OrderWandBlobs(cam, o, px, &ordered));
}

TEST(WorldFrame, UnlabelledAlignmentFindsTheLFrame) {
  const std::vector<Eigen::Vector3d> model = LFrameSpec().markers_mm;
  const Rigid3d truth(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
      Eigen::Vector3d(100, -50, 900));
  std::vector<Eigen::Vector3d> measured;
  for (int k : {3, 1, 0, 2}) measured.push_back(truth.Inverse() * model[k]);
  Result<PointAlignment> a = AlignUnlabelled(measured, model);
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_LT(a->rms_mm, 1e-9);
  EXPECT_EQ(a->source_of_target, (std::vector<int>{2, 1, 3, 0}));
  EXPECT_LT((a->target_from_source.translation - truth.translation).norm(), 1e-9);
}

TEST(WandCalibration, RoomWand8MatchesTheSimulatorsRigAfterTheLFrame) {
  Result<Scenario> wand = BuiltinScenario("room-wand-8");
  ASSERT_TRUE(wand.ok());
  std::mt19937_64 rng(7);
  // Every 4th frame of the 60 s: 450 wand poses.
  const std::vector<WandObservation> obs = WandObservations(*wand, 4, &rng);
  WandCalibrationOptions opts;
  opts.noise_px = kNoisePx;
  Result<WandCalibrationResult> res = CalibrateWand(wand->rig, obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  std::printf("%s", WandCalibrationReport(*res).c_str());
  const WandQuality& q = res->quality;
  EXPECT_LT(q.rms_px, 1.5 * kNoisePx);
  EXPECT_LE(q.length_error_rms_mm, 0.1);
  EXPECT_GT(q.frames, 300);
  for (const WandCameraQuality& c : q.cameras) {
    EXPECT_GT(c.observations, 50);
    EXPECT_GT(c.coverage_fraction, 0.5);
  }

  const RigError e = CompareInTheWorld(res->rig, wand->rig, &rng);
  EXPECT_LT(e.worst_mm, 1.0);
  EXPECT_LT(e.worst_deg, 0.02);
}

// The 2-marker wand: each camera's two blobs in a random order (its ends look alike), and
// in some observations what a room gives besides the wand: a stray reflection (3 blobs),
// an end hidden (1 blob), or an end hidden while a reflection elsewhere makes up the pair
// (2 blobs, one of them not the wand: only the geometry across cameras tells).
TEST(WandCalibration, RoomWand2MatchesTheSimulatorsRigAfterTheLFrame) {
  Result<Scenario> wand = BuiltinScenario("room-wand2-8");
  ASSERT_TRUE(wand.ok());
  std::mt19937_64 rng(7);
  std::vector<WandObservation> obs = WandObservations(*wand, 4, &rng);
  std::uniform_real_distribution<double> u(0, 1);
  int stray = 0, hidden = 0, replaced = 0;
  for (WandObservation& o : obs) {
    std::shuffle(o.blobs_px.begin(), o.blobs_px.end(), rng);
    if (o.blobs_px.size() != 2) continue;
    const double r = u(rng);
    const Eigen::Vector2d elsewhere =
        Eigen::Vector2d(50, 50) + DrawVector2(u, rng).cwiseProduct(Eigen::Vector2d(1180, 924));
    if (r < 0.02) {
      o.blobs_px.push_back(elsewhere);
      ++stray;
    } else if (r < 0.04) {
      o.blobs_px.pop_back();
      ++hidden;
    } else if (r < 0.06) {
      o.blobs_px.back() = elsewhere;
      ++replaced;
    }
  }
  WandCalibrationOptions opts;
  opts.offsets_mm = {0, 500};
  opts.noise_px = kNoisePx;
  Result<WandCalibrationResult> res = CalibrateWand(wand->rig, obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  std::printf("%s", WandCalibrationReport(*res).c_str());
  std::printf("added: %d stray reflections, %d hidden ends, %d ends replaced by a reflection\n",
              stray, hidden, replaced);
  const WandQuality& q = res->quality;
  EXPECT_EQ(q.markers, 2);
  EXPECT_LT(q.rms_px, 1.5 * kNoisePx);  // no wrong pairing or replaced end kept
  EXPECT_LE(q.length_error_rms_mm, 0.1);
  EXPECT_GT(q.frames, 300);
  int rejected = 0;
  for (const WandCameraQuality& c : q.cameras) {
    EXPECT_GT(c.observations, 50);
    EXPECT_GT(c.coverage_fraction, 0.5);
    rejected += c.rejected;
  }
  EXPECT_GE(rejected, stray + hidden + replaced);
  const RigError e = CompareInTheWorld(res->rig, wand->rig, &rng);
  EXPECT_LT(e.worst_mm, 1.0);
  EXPECT_LT(e.worst_deg, 0.02);

  // The coverage picture: its levelled frame on the true rig is the room's (z up, the
  // cameras 2.5 m up looking down at 0.9 m), and it encodes as a PNG.
  WandCalibrationResult truth = *res;
  truth.rig = wand->rig;
  const Rigid3d level = LevelledViewFrame(truth);
  const double tilt_deg =
      std::acos(
          std::clamp(level.RotationMatrix().row(2).dot(Eigen::Vector3d::UnitZ()), -1.0, 1.0)) *
      180 / M_PI;
  EXPECT_LT(tilt_deg, 1.0);
  const cv::Mat img = DrawWandCoverage(*res);
  ASSERT_FALSE(img.empty());
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", img, png));
  EXPECT_EQ(cv::imdecode(png, cv::IMREAD_COLOR).size(), img.size());
  std::printf("levelled frame tilted %.3f deg from the room's z; coverage picture %dx%d\n",
              tilt_deg, img.cols, img.rows);
}

TEST(WandCalibration, RefusesAWandOfOtherThanTwoOrThreeMarkers) {
  WandCalibrationOptions o;
  o.offsets_mm = {0, 100, 200, 500};
  EXPECT_NE(o.Validate(), "");
  o.offsets_mm = {0};
  EXPECT_NE(o.Validate(), "");
  o.offsets_mm = {0, -500};
  EXPECT_NE(o.Validate(), "");
  o.offsets_mm = {0, 500};
  EXPECT_EQ(o.Validate(), "");
  Result<WandCalibrationResult> r =
      CalibrateWand(RoomRig(), {}, WandCalibrationOptions{{0, 250, 500}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("middle"), std::string::npos);
}

}  // namespace
}  // namespace ocelli
