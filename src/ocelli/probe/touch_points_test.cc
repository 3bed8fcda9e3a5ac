#include "ocelli/probe/touch_points.h"

#include <gtest/gtest.h>

#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

const Eigen::Vector3d kTip(0, 0, -120);

// A stylus at 30 fps whose tip moves at 20 mm/s between `targets` and rests 1 s on each,
// tilted differently at every target; tip noise sigma per axis.
struct Stream {
  std::vector<StylusPose> poses;
  std::vector<Eigen::Vector3d> targets;
  std::vector<double> dwell_mid_s;
};

Stream MakeStream(double noise_mm, uint32_t seed) {
  Stream s;
  s.targets = {{0, 0, 0}, {30, 0, 0}, {30, 40, 5}, {0, 40, -5}, {15, 20, 20}};
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, noise_mm);
  const double fps = 30, speed = 20, dwell = 1.0;
  double t = 0;
  int frame = 0;
  auto emit = [&](const Eigen::Vector3d& tip_world, const Eigen::Quaterniond& R) {
    const Eigen::Vector3d noisy = tip_world + DrawVector3(g, rng);
    s.poses.push_back({frame++, t, Rigid3d(R, noisy - R * kTip)});
    t += 1 / fps;
  };
  Eigen::Vector3d at = s.targets[0] + Eigen::Vector3d(0, 0, 30);
  for (size_t k = 0; k < s.targets.size(); ++k) {
    const Eigen::Quaterniond R(Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d(1, 0.5, 0).normalized()));
    const Eigen::Vector3d to = s.targets[k];
    const double len = (to - at).norm();
    for (double d = 0; d < len; d += speed / fps) emit(at + (to - at) * (d / len), R);
    const double start = t;
    while (t < start + dwell) emit(to, R);
    s.dwell_mid_s.push_back(start + 0.5 * dwell);
    at = to;
  }
  return s;
}

StylusTip Tip() {
  StylusTip tip;
  tip.tip_in_body_mm = kTip;
  return tip;
}

TEST(TouchPoints, OnePointPerDwellNoiseFree) {
  const Stream s = MakeStream(0, 1);
  Result<std::vector<TouchPoint>> t = TouchPointsFromDwells(s.poses, Tip());
  ASSERT_TRUE(t.ok()) << t.status().message();
  ASSERT_EQ(t->size(), s.targets.size());
  for (size_t k = 0; k < s.targets.size(); ++k) {
    EXPECT_LT(((*t)[k].tip_mm - s.targets[k]).norm(), 1e-9) << k;
    EXPECT_LT((*t)[k].sd_mm, 1e-9);
    EXPECT_GE((*t)[k].n_poses, 20);
    // The shaft points from the tip to the body origin: the body's +z, tilted at target k.
    const Eigen::Vector3d up = Eigen::AngleAxisd(0.2 * k, Eigen::Vector3d(1, 0.5, 0).normalized()) *
                               Eigen::Vector3d::UnitZ();
    EXPECT_LT(((*t)[k].shaft_dir - up).norm(), 1e-9);
  }
}

TEST(TouchPoints, NoisyDwellsAverageTheNoise) {
  const double sigma = 0.1;
  const Stream s = MakeStream(sigma, 2);
  Result<std::vector<TouchPoint>> t = TouchPointsFromDwells(s.poses, Tip());
  ASSERT_TRUE(t.ok()) << t.status().message();
  ASSERT_EQ(t->size(), s.targets.size());
  for (size_t k = 0; k < s.targets.size(); ++k) {
    const TouchPoint& p = (*t)[k];
    // The mean of n samples: |error| has sd sigma sqrt(3 / n); 4 of them.
    EXPECT_LT((p.tip_mm - s.targets[k]).norm(), 4 * sigma * std::sqrt(3.0 / p.n_poses)) << k;
    EXPECT_NEAR(p.sd_mm, sigma * std::sqrt(3.0), 0.06);
  }
}

TEST(TouchPoints, OnCommandTakesTheWindowBefore) {
  const Stream s = MakeStream(0, 3);
  Result<std::vector<TouchPoint>> t = TouchPointsAtTimes(s.poses, Tip(), s.dwell_mid_s, 0.2);
  ASSERT_TRUE(t.ok()) << t.status().message();
  ASSERT_EQ(t->size(), s.targets.size());
  for (size_t k = 0; k < s.targets.size(); ++k) {
    EXPECT_LT(((*t)[k].tip_mm - s.targets[k]).norm(), 1e-9);
    EXPECT_EQ((*t)[k].n_poses, 7);  // 0.2 s at 30 fps, both ends included
  }
  const std::vector<int64_t> frames = {s.poses[10].frame};
  Result<std::vector<TouchPoint>> f = TouchPointsAtFrames(s.poses, Tip(), frames, 0);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ((*f)[0].n_poses, 1);
  EXPECT_FALSE(TouchPointsAtFrames(s.poses, Tip(), {99999}).ok());
  EXPECT_FALSE(TouchPointsAtTimes(s.poses, Tip(), {-5.0}).ok());
}

TEST(TouchPoints, RefusesBadOptionsAndOrder) {
  Stream s = MakeStream(0, 4);
  DwellOptions o;
  o.dwell_speed_mm_per_s = 0;
  EXPECT_FALSE(TouchPointsFromDwells(s.poses, Tip(), o).ok());
  std::swap(s.poses[3], s.poses[4]);
  Result<std::vector<TouchPoint>> t = TouchPointsFromDwells(s.poses, Tip());
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("out of time order"), std::string::npos);
}

TEST(TouchPoints, CsvRoundTrip) {
  const Stream s = MakeStream(0.05, 5);
  Result<std::vector<TouchPoint>> t = TouchPointsFromDwells(s.poses, Tip());
  ASSERT_TRUE(t.ok());
  const std::string path = testing::TempDir() + "/touches.csv";
  ASSERT_TRUE(WriteTouchesCsv(path, *t).ok());
  Result<std::vector<TouchPoint>> back = ReadTouchesCsv(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->size(), t->size());
  for (size_t k = 0; k < t->size(); ++k) {
    EXPECT_LT(((*back)[k].tip_mm - (*t)[k].tip_mm).norm(), 1e-9);
    EXPECT_LT(((*back)[k].shaft_dir - (*t)[k].shaft_dir).norm(), 1e-9);
    EXPECT_EQ((*back)[k].n_poses, (*t)[k].n_poses);
  }
  const std::string bad = testing::TempDir() + "/bad_touches.csv";
  std::FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("x_mm,y_mm,z_mm\n1,2,3\n1,zwei,3\n", f);
  std::fclose(f);
  back = ReadTouchesCsv(bad);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.status().message().find("bad_touches.csv:3:"), std::string::npos)
      << back.status().message();
}

}  // namespace
}  // namespace ocelli
