#include "ocelli/track/rts_smoother.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Truth: a ball in flight, p(t) = p0 + v0 t + g t^2 / 2 (v0 = 8 m/s, g = 9.81 m/s^2),
// 25 Hz for 2 s, measured with N(0, 5 mm) noise per axis (the variance given). The
// causal filter must beat the raw points, the smoother (every sample from all samples)
// must beat them by at least a fifth, and both must report standard deviations that fit
// their actual errors (mean squared error over variance near 1 per axis).
TEST(FilterAndSmooth, SmootherBeatsFilterBeatsRaw) {
  const Eigen::Vector3d p0(0, 0, 1000), v0(8000, 2000, 3000), g(0, 0, -9810);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0.0, 5.0);
  std::vector<double> t, r;
  std::vector<Eigen::Vector3d> z, truth;
  for (int k = 0; k < 50; ++k) {
    const double tk = k / 25.0;
    truth.push_back(p0 + v0 * tk + 0.5 * g * tk * tk);
    z.push_back(truth.back() + DrawVector3(noise, rng));
    t.push_back(tk);
    r.push_back(25.0);
  }
  const TrackEstimates e = FilterAndSmooth(t, z, r, ConstantAccelerationOptions::ForMillimetres());
  ASSERT_EQ(e.filtered.size(), 50u);
  ASSERT_EQ(e.smoothed.size(), 50u);
  double raw = 0, filtered = 0, smoothed = 0, nees_f = 0, nees_s = 0, vel = 0;
  // The first 5 samples are the filter's start-up (its velocity is still being learnt).
  int n = 0;
  for (int k = 5; k < 50; ++k) {
    const double ef = (e.filtered[k].position - truth[k]).squaredNorm();
    const double es = (e.smoothed[k].position - truth[k]).squaredNorm();
    raw += (z[k] - truth[k]).squaredNorm();
    filtered += ef;
    smoothed += es;
    nees_f += ef / (3 * std::pow(e.filtered[k].position_sd, 2));
    nees_s += es / (3 * std::pow(e.smoothed[k].position_sd, 2));
    vel += (e.smoothed[k].velocity - (v0 + g * t[k])).squaredNorm();
    ++n;
  }
  raw = std::sqrt(raw / n);
  filtered = std::sqrt(filtered / n);
  smoothed = std::sqrt(smoothed / n);
  std::printf(
      "flight, 5 mm noise: rmse raw %.2f, filtered %.2f, smoothed %.2f mm; "
      "NEES/axis filtered %.2f smoothed %.2f; smoothed velocity rmse %.0f mm/s\n",
      raw, filtered, smoothed, nees_f / n, nees_s / n, std::sqrt(vel / n));
  EXPECT_LT(filtered, raw);
  EXPECT_LE(smoothed, 0.8 * raw);
  EXPECT_LT(smoothed, filtered);
  EXPECT_GT(nees_f / n, 0.2);
  EXPECT_LT(nees_f / n, 3.0);
  EXPECT_GT(nees_s / n, 0.2);
  EXPECT_LT(nees_s / n, 3.0);
  EXPECT_LT(std::sqrt(vel / n), 500.0);  // vs 8.8 m/s
}

}  // namespace
}  // namespace ocelli
