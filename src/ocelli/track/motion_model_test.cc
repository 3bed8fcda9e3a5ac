#include "ocelli/track/motion_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Truth: an exact constant-acceleration trajectory p(t) = p0 + v0 t + a t^2 / 2 in
// pixels, sampled at irregular intervals (20..40 Hz) with N(0, 0.5 px) noise per axis.
// A filter whose model contains the truth must (a) end with errors well under the
// measurement noise and (b) report a covariance consistent with its actual errors.
TEST(ConstantAccelerationFilter, FollowsNoisyConstantAccelerationIn2d) {
  const Eigen::Vector2d p0(320, 240), v0(150, -80), a(-60, 40);  // px, px/s, px/s^2
  auto truth = [&](double t) -> Eigen::Vector2d { return p0 + v0 * t + 0.5 * a * t * t; };
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::uniform_real_distribution<double> interval(1.0 / 40, 1.0 / 20);

  ConstantAccelerationOptions options;
  options.process_jerk_std = 10.0;  // the truth has zero jerk: a small q is the right model
  options.measurement_std = 0.5;
  double t = 0;
  auto measure = [&](double time) {
    return Eigen::Vector2d(truth(time) + DrawVector2(noise, rng));
  };
  ConstantAccelerationFilter<2> filter(options, measure(t), t);
  double sq_pos = 0, sq_vel = 0, sq_acc = 0, nees = 0, sq_pred = 0;
  int n = 0;
  for (int k = 1; k < 400; ++k) {
    t += interval(rng);
    if (k >= 200) {
      const Eigen::Vector2d pred_err = filter.Predict(t) - truth(t);
      sq_pred += pred_err.squaredNorm();
    }
    filter.Update(measure(t), t);
    if (k >= 200) {
      const Eigen::Vector2d e = filter.position() - truth(t);
      sq_pos += e.squaredNorm() / 2;
      sq_vel += (filter.velocity() - (v0 + a * t)).squaredNorm() / 2;
      sq_acc += (filter.acceleration() - a).squaredNorm() / 2;
      nees += e.squaredNorm() / filter.axis_covariance()(0, 0);
      ++n;
    }
  }
  const double rms_pos = std::sqrt(sq_pos / n), rms_vel = std::sqrt(sq_vel / n),
               rms_acc = std::sqrt(sq_acc / n), rms_pred = std::sqrt(sq_pred / n / 2);
  RecordProperty("rms_position_px", std::to_string(rms_pos));
  std::printf(
      "CA 2-D: rms position %.3f px, one-step prediction %.3f px, velocity %.3f px/s, "
      "acceleration %.3f px/s^2, mean NEES %.2f (2 expected)\n",
      rms_pos, rms_pred, rms_vel, rms_acc, nees / n);
  // The filter averages: its errors are clearly below the 0.5 px measurement noise
  // (steady state for q = 10^2 is ~0.55 sigma, which the NEES below confirms).
  EXPECT_LT(rms_pos, 0.35);
  EXPECT_LT(rms_pred, 0.4);  // and predicts nearly as well as it filters
  EXPECT_LT(rms_vel, 5.0);   // vs 150 px/s true speed
  EXPECT_LT(rms_acc, 30.0);  // vs 72 px/s^2 true acceleration
  // NEES of a 2-D error: chi-square with 2 dof if the covariance is right.
  EXPECT_GT(nees / n, 0.5);
  EXPECT_LT(nees / n, 4.0);
}

// Truth: a 100 mm circle at 1 rev/s (speed 628 mm/s, jerk 2.5e4 mm/s^3, not constant
// acceleration) sampled at 100 Hz with N(0, 0.5 mm) noise. The one-step prediction is
// what the association uses: it must stay within a few measurement sigmas.
TEST(ConstantAccelerationFilter, PredictsAFastCircleIn3d) {
  const double r = 100, w = 2 * M_PI, dt = 0.01;
  auto truth = [&](double t) {
    return Eigen::Vector3d(r * std::cos(w * t), r * std::sin(w * t), 500 + 20 * t);
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.5);
  auto measure = [&](double t) { return Eigen::Vector3d(truth(t) + DrawVector3(noise, rng)); };
  ConstantAccelerationFilter<3> filter(ConstantAccelerationOptions::ForMillimetres(), measure(0),
                                       0);
  double sq_pred = 0, max_pred = 0;
  int n = 0;
  for (int k = 1; k < 300; ++k) {
    const double t = k * dt;
    if (k >= 50) {
      const double e = (filter.Predict(t) - truth(t)).norm();
      sq_pred += e * e;
      max_pred = std::max(max_pred, e);
      ++n;
    }
    filter.Update(measure(t), t);
  }
  const double rms = std::sqrt(sq_pred / n);
  std::printf("CA 3-D circle: one-step prediction rms %.3f mm, max %.3f mm\n", rms, max_pred);
  EXPECT_LT(rms, 1.5);  // under twice the 3-D noise norm (0.87 mm rms)
  EXPECT_LT(max_pred, 3.5);
}

TEST(ConstantAccelerationFilter, CoastingGrowsUncertaintyAndExtrapolates) {
  ConstantAccelerationOptions options;
  ConstantAccelerationFilter<2> filter(options, Eigen::Vector2d(0, 0), 0.0);
  // Exact measurements of x = 100 t, y = 50 t^2 (a = 100 px/s^2).
  for (int k = 1; k <= 30; ++k) {
    const double t = k / 30.0;
    filter.Update(Eigen::Vector2d(100 * t, 50 * t * t), t);
  }
  const double var_before = filter.PredictedCovariance(1.0)(0, 0);
  filter.Coast(1.1);
  filter.Coast(1.2);
  EXPECT_GT(filter.axis_covariance()(0, 0), var_before);
  // Three frames of coasting follow the parabola closely.
  const Eigen::Vector2d expected(100 * 1.2, 50 * 1.2 * 1.2);
  EXPECT_LT((filter.position() - expected).norm(), 1.0);
  EXPECT_NEAR(filter.time_s(), 1.2, 1e-12);
}

// Truth: a point at 10 m/s (400 mm per frame at 25 Hz), measured exactly. The second
// measurement starts the velocity by differencing, so the third frame is predicted where
// it is (to rounding), whatever the velocity prior was.
TEST(ConstantAccelerationFilter, SecondPointStartsTheVelocity) {
  const Eigen::Vector3d v(10000, -2000, 500);  // mm/s
  const double dt = 0.04;
  ConstantAccelerationOptions options = ConstantAccelerationOptions::ForMillimetres();
  options.initial_velocity_std = 1.0;  // a prior that knows nothing of the speed
  ConstantAccelerationFilter3d filter(options, Eigen::Vector3d::Zero(), 0.0);
  filter.Update(v * dt, dt);
  EXPECT_LT((filter.velocity() - v).norm(), 1e-9);
  EXPECT_LT((filter.Predict(2 * dt) - 2 * dt * v).norm(), 1e-9);
  // Its variance is that of a difference of two measurements over dt.
  const double r = options.measurement_std * options.measurement_std;
  EXPECT_NEAR(filter.axis_covariance()(1, 1), 2 * r / (dt * dt), 1e-9);
  // Without it the tight prior holds the velocity near zero.
  options.two_point_start = false;
  ConstantAccelerationFilter3d prior_only(options, Eigen::Vector3d::Zero(), 0.0);
  prior_only.Update(v * dt, dt);
  EXPECT_GT((prior_only.velocity() - v).norm(), 0.5 * v.norm());
}

// Truth: the same point, its first two measurements two frames apart (the frame between
// missed: the filter coasts through it). The velocity is the difference over the two
// frames, not over the one since the coast, so the next frame is predicted where it is;
// taking the interval from the coast doubled the speed and put that frame 400 mm off.
TEST(ConstantAccelerationFilter, SecondPointAfterAMissedFrameStartsTheVelocity) {
  const Eigen::Vector3d v(10000, -2000, 500);  // mm/s
  const double dt = 0.04;
  ConstantAccelerationOptions options = ConstantAccelerationOptions::ForMillimetres();
  ConstantAccelerationFilter3d filter(options, Eigen::Vector3d::Zero(), 0.0);
  filter.Coast(dt);
  filter.Update(2 * dt * v, 2 * dt);
  EXPECT_LT((filter.velocity() - v).norm(), 1e-9);
  EXPECT_LT((filter.Predict(3 * dt) - 3 * dt * v).norm(), 1e-9);
  const double r = options.measurement_std * options.measurement_std;
  EXPECT_NEAR(filter.axis_covariance()(1, 1), 2 * r / (4 * dt * dt), 1e-9);
}

// Truth: x = 1000 t px until t = 0.5 s, then the motion reverses (a bounce): x falls at
// 1000 px/s; 100 Hz, N(0, 0.5 px) noise. Without inflation the filter overshoots and
// drags behind for many frames; with it the first measurement past the bounce (far
// outside 4 sigma) opens the covariance and the filter is back on the path within a few
// frames. Before the bounce the model is right and inflation (4 sigma: 0.03 % per
// update in 2-D) is nearly never triggered.
TEST(ConstantAccelerationFilter, InflationFollowsABounce) {
  auto truth = [](double t) { return t < 0.5 ? 1000 * t : 1000 * (1.0 - t); };
  auto run = [&](double inflation_sigmas, int* inflations_before) {
    ConstantAccelerationOptions options;
    options.measurement_std = 0.5;
    options.inflation_sigmas = inflation_sigmas;
    std::mt19937 rng(3);
    std::normal_distribution<double> noise(0.0, 0.5);
    ConstantAccelerationFilter<2> f(options, Eigen::Vector2d(truth(0), 0), 0.0);
    double sq = 0;
    int n = 0;
    for (int k = 1; k <= 80; ++k) {
      const double t = k * 0.01;
      const Eigen::Vector2d e = DrawVector2(noise, rng);
      f.Update(Eigen::Vector2d(truth(t) + e.x(), e.y()), t);
      if (t < 0.5) *inflations_before = f.num_inflations();
      if (t > 0.5 && t <= 0.6) {  // the ten frames after the bounce
        sq += std::pow(f.position().x() - truth(t), 2);
        ++n;
      }
    }
    return std::sqrt(sq / n);
  };
  int before_on = 0, before_off = 0;
  const double rms_on = run(4.0, &before_on);
  const double rms_off = run(0.0, &before_off);
  std::printf("bounce: rms error over 10 frames after it %.2f px with inflation, %.2f without\n",
              rms_on, rms_off);
  EXPECT_LT(rms_on, 0.5 * rms_off);
  EXPECT_LT(rms_on, 10.0);  // one frame of motion is 10 px
  EXPECT_LE(before_on, 1);  // of 49 updates on the right model
}

TEST(ConstantAccelerationFilter, RejectsBadOptionsAndBackwardTime) {
  ConstantAccelerationOptions options;
  EXPECT_EQ(options.Validate(), "");
  options.measurement_std = 0;
  EXPECT_NE(options.Validate().find("measurement_std"), std::string::npos);
  EXPECT_THROW(ConstantAccelerationFilter<2>(options, Eigen::Vector2d::Zero(), 0), CheckError);
  options = {};
  options.process_jerk_std = std::nan("");
  EXPECT_NE(options.Validate().find("process_jerk_std"), std::string::npos);
  ConstantAccelerationFilter<2> filter(ConstantAccelerationOptions(), Eigen::Vector2d::Zero(), 1);
  EXPECT_THROW(filter.Predict(0.5), CheckError);
}

}  // namespace
}  // namespace ocelli
