#include "ocelli/probe/pivot_calibration.h"

#include <gtest/gtest.h>

#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Poses of a stylus whose tip (tip_in_body) is held at `pivot`, tilted up to `max_deg`
// about random horizontal axes and turned about its shaft; pose noise as given.
std::vector<StylusPose> PivotPoses(const Eigen::Vector3d& tip, const Eigen::Vector3d& pivot, int n,
                                   double max_deg, double t_noise_mm, double r_noise_deg,
                                   uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<StylusPose> poses;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = DrawVector2(u, rng);
    const Eigen::Vector3d axis(a.x(), a.y(), 0);
    const Eigen::Vector2d angles = DrawVector2(u, rng);
    Eigen::Quaterniond R(Eigen::AngleAxisd(max_deg * M_PI / 180 * angles.x(), axis.normalized()) *
                         Eigen::AngleAxisd(M_PI * angles.y(), Eigen::Vector3d::UnitZ()));
    Eigen::Vector3d t = pivot - R * tip;
    const Eigen::Vector3d w = DrawVector3(g, rng);
    R = Eigen::Quaterniond(Eigen::AngleAxisd(r_noise_deg * M_PI / 180 * w.norm(), w.normalized())) *
        R;
    t += t_noise_mm * DrawVector3(g, rng);
    poses.push_back({i, i / 30.0, Rigid3d(R, t)});
  }
  return poses;
}

const Eigen::Vector3d kTip(2.5, -1.5, -130);
const Eigen::Vector3d kPivot(12, -30, -60);

TEST(PivotCalibration, NoiseFreeIsExact) {
  const auto poses = PivotPoses(kTip, kPivot, 40, 30, 0, 0, 1);
  Result<PivotCalibration> c = CalibratePivot(poses);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_LT((c->tip_in_body_mm - kTip).norm(), 1e-9);
  EXPECT_LT((c->pivot_in_world_mm - kPivot).norm(), 1e-9);
  EXPECT_LT(c->residual_max_mm, 1e-9);
  EXPECT_EQ(c->poses, 40);
  EXPECT_GT(c->rotation_spread_deg, 10);
}

TEST(PivotCalibration, NoisyWithinTheNoiseBound) {
  // 0.05 mm per axis and 0.02 deg: at 130 mm the rotation noise adds 0.045 mm, so each
  // pose's tip is off by about sqrt(3) * 0.067 = 0.12 mm.
  const auto poses = PivotPoses(kTip, kPivot, 300, 25, 0.05, 0.02, 2);
  Result<PivotCalibration> c = CalibratePivot(poses);
  ASSERT_TRUE(c.ok()) << c.status().message();
  const double err = (c->tip_in_body_mm - kTip).norm();
  EXPECT_GT(c->tip_sd_mm, 0);
  EXPECT_LT(err, 4 * std::sqrt(3.0) * c->tip_sd_mm);
  EXPECT_LT(err, 0.05);
  EXPECT_NEAR(c->residual_rms_mm, 0.12, 0.04);
}

TEST(PivotCalibration, HuberResistsASlippedTip) {
  auto poses = PivotPoses(kTip, kPivot, 100, 25, 0.02, 0.01, 3);
  // The tip slipped 4 mm for ten poses.
  for (int i = 40; i < 50; ++i) poses[i].world_from_body.translation += Eigen::Vector3d(4, 0, 0);
  PivotCalibrationOptions linear;
  linear.huber_mm = 0;
  Result<PivotCalibration> l = CalibratePivot(poses, linear);
  Result<PivotCalibration> h = CalibratePivot(poses);
  ASSERT_TRUE(l.ok() && h.ok());
  EXPECT_LT((h->tip_in_body_mm - kTip).norm(), 0.5 * (l->tip_in_body_mm - kTip).norm());
}

TEST(PivotCalibration, RefusesTooFewPosesAndOneAxis) {
  const auto few = PivotPoses(kTip, kPivot, 5, 30, 0, 0, 4);
  Result<PivotCalibration> c = CalibratePivot(few);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("at least 10 poses"), std::string::npos);

  // Turned about its shaft only: the tip could be anywhere along the shaft.
  std::vector<StylusPose> spin;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Quaterniond R(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    spin.push_back({i, i / 30.0, Rigid3d(R, kPivot - R * kTip)});
  }
  c = CalibratePivot(spin);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(c.status().message().find("turned too little"), std::string::npos);
}

TEST(StylusTipFile, RoundTripsAndRefusesUnknownKeys) {
  StylusTip tip;
  tip.body = "stylus";
  tip.tip_in_body_mm = kTip;
  tip.tip_radius_mm = 3;
  tip.pivot_in_world_mm = kPivot;
  tip.residual_rms_mm = 0.05;
  tip.poses = 12;
  const std::string path = testing::TempDir() + "/tip.yaml";
  ASSERT_TRUE(WriteStylusTipYaml(path, tip).ok());
  Result<StylusTip> back = ReadStylusTipYaml(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->body, "stylus");
  EXPECT_LT((back->tip_in_body_mm - kTip).norm(), 1e-9);
  EXPECT_EQ(back->tip_radius_mm, 3);
  EXPECT_EQ(back->poses, 12);

  const std::string bad = testing::TempDir() + "/bad_tip.yaml";
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs("body: s\ntip_in_body_mm: [0, 0, -100]\ntip_radius: 3\n", f);
    std::fclose(f);
  }
  back = ReadStylusTipYaml(bad);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.status().message().find("bad_tip.yaml:3"), std::string::npos)
      << back.status().message();
}

}  // namespace
}  // namespace ocelli
