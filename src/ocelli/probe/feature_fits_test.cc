#include "ocelli/probe/feature_fits.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

constexpr double kTipR = 3;

// Tip-ball centres touching a sphere (centre c, radius R) from outside on its upper cap
// (up to 70 deg from the top), the shaft along the outward normal tilted a little.
void SphereTouches(const Eigen::Vector3d& c, double R, int n, double noise, uint32_t seed,
                   std::vector<Eigen::Vector3d>* p, std::vector<Eigen::Vector3d>* shaft) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, noise);
  for (int i = 0; i < n; ++i) {
    const double polar = 70 * M_PI / 180 * std::sqrt(u(rng)), az = 2 * M_PI * u(rng);
    const Eigen::Vector3d dir(std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az),
                              std::cos(polar));
    p->push_back(c + (R + kTipR) * dir + DrawVector3(g, rng));
    shaft->push_back((dir + Eigen::Vector3d(0, 0, 0.5)).normalized());
  }
}

TEST(FeatureFits, PlaneExactAndCompensated) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.1, 1).normalized();
  const Eigen::Vector3d o(5, 6, 7);
  Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  std::vector<Eigen::Vector3d> p, shaft;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      p.push_back(o + kTipR * n + (10.0 * i) * u + (7.0 * j - 3) * v);  // tip centres
      shaft.push_back(n);
    }
  FeatureFitOptions opt;
  opt.tip_radius_mm = kTipR;
  Result<Feature> f = FitFeature(FeatureKind::kPlane, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_LT((f->direction - n).norm(), 1e-12);     // towards the stylus
  EXPECT_LT(std::abs(n.dot(f->point - o)), 1e-9);  // on the part's surface
  EXPECT_LT(f->rms_mm, 1e-9);
  EXPECT_EQ(f->points, 20);

  // The stylus below instead: the normal flips, the surface is below the centres.
  for (Eigen::Vector3d& s : shaft) s = -s;
  f = FitFeature(FeatureKind::kPlane, p, shaft, opt);
  ASSERT_TRUE(f.ok());
  EXPECT_LT((f->direction + n).norm(), 1e-12);
  EXPECT_NEAR(n.dot(f->point - o), 2 * kTipR, 1e-9);

  // No shafts and no side given: refused, with the reason.
  f = FitFeature(FeatureKind::kPlane, p, {}, opt);
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kDegenerate);
  opt.plane_stylus_side = Eigen::Vector3d::UnitZ();
  EXPECT_TRUE(FitFeature(FeatureKind::kPlane, p, {}, opt).ok());
}

TEST(FeatureFits, SphereExactNoisyAndCompensated) {
  const Eigen::Vector3d c(10, -5, 3);
  const double R = 25;
  std::vector<Eigen::Vector3d> p, shaft;
  SphereTouches(c, R, 25, 0, 1, &p, &shaft);
  FeatureFitOptions opt;
  opt.tip_radius_mm = kTipR;
  Result<Feature> f = FitFeature(FeatureKind::kSphere, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_LT((f->point - c).norm(), 1e-9);
  EXPECT_NEAR(f->centres_radius_mm, R + kTipR, 1e-9);
  EXPECT_NEAR(f->radius_mm, R, 1e-9);
  EXPECT_TRUE(f->stylus_outside);

  // Noise 0.05 mm per axis on 25 points over a 70 deg cap: the radius's standard error is
  // about sigma / sqrt(n) times the cap's conditioning (~2 here); 4 of those.
  p.clear();
  shaft.clear();
  const double sigma = 0.05;
  SphereTouches(c, R, 25, sigma, 2, &p, &shaft);
  f = FitFeature(FeatureKind::kSphere, p, shaft, opt);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->radius_mm, R, 4 * 2 * sigma / std::sqrt(25.0));
  EXPECT_NEAR(f->rms_mm, sigma, 0.6 * sigma);

  // Touched from inside (a spherical cup): larger by the tip radius.
  opt.side = StylusSide::kInside;
  f = FitFeature(FeatureKind::kSphere, p, shaft, opt);
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->stylus_outside);
  EXPECT_NEAR(f->radius_mm, R + 2 * kTipR, 0.1);
}

TEST(FeatureFits, CylinderFromAPatch) {
  // A shaft of radius 40 along a tilted axis, touched over 120 degrees of its side.
  const Eigen::Vector3d a = Eigen::Vector3d(1, 0.3, 0.2).normalized();
  const Eigen::Vector3d c(-20, 15, 8);
  const double R = 40;
  Eigen::Vector3d u = a.unitOrthogonal(), v = a.cross(u);
  std::vector<Eigen::Vector3d> p, shaft;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j) {
      const double ang = (-60 + 24.0 * j + 3 * i) * M_PI / 180, h = -50 + 20.0 * i;
      const Eigen::Vector3d radial = std::cos(ang) * u + std::sin(ang) * v;
      p.push_back(c + h * a + (R + kTipR) * radial);
      shaft.push_back(radial);
    }
  FeatureFitOptions opt;
  opt.tip_radius_mm = kTipR;
  Result<Feature> f = FitFeature(FeatureKind::kCylinder, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_LT(std::abs(std::abs(f->direction.dot(a)) - 1), 1e-12);
  EXPECT_NEAR(f->radius_mm, R, 1e-8);
  const Eigen::Vector3d d = f->point - c;
  EXPECT_LT((d - d.dot(a) * a).norm(), 1e-8);  // on the true axis
  EXPECT_LT(f->rms_mm, 1e-8);

  // A bore: the stylus inside, shafts pointing inwards.
  for (Eigen::Vector3d& s : shaft) s = -s;
  for (size_t i = 0; i < p.size(); ++i) p[i] += 2 * kTipR * shaft[i];  // centres at R - tip
  f = FitFeature(FeatureKind::kCylinder, p, shaft, opt);
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->stylus_outside);
  EXPECT_NEAR(f->radius_mm, R, 1e-8);
}

TEST(FeatureFits, CircleIn3d) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.3, 0.4, 1).normalized();
  const Eigen::Vector3d c(1, 2, 3);
  const double R = 15;  // a bore of 30 mm, touched from inside
  Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  std::vector<Eigen::Vector3d> p, shaft;
  for (int k = 0; k < 8; ++k) {
    const double ang = 2 * M_PI * k / 8 + 0.1;
    const Eigen::Vector3d radial = std::cos(ang) * u + std::sin(ang) * v;
    p.push_back(c + (R - kTipR) * radial);
    shaft.push_back((n - 0.5 * radial).normalized());  // leaning in, towards the centre
  }
  FeatureFitOptions opt;
  opt.tip_radius_mm = kTipR;
  Result<Feature> f = FitFeature(FeatureKind::kCircle, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_LT((f->point - c).norm(), 1e-9);
  EXPECT_LT(std::abs(std::abs(f->direction.dot(n)) - 1), 1e-12);
  EXPECT_FALSE(f->stylus_outside);
  EXPECT_NEAR(f->radius_mm, R, 1e-9);
  // Shafts along the normal do not tell the side: refused unless given.
  for (Eigen::Vector3d& s : shaft) s = n;
  EXPECT_EQ(FitFeature(FeatureKind::kCircle, p, shaft, opt).status().code(),
            StatusCode::kDegenerate);
  opt.side = StylusSide::kInside;
  EXPECT_TRUE(FitFeature(FeatureKind::kCircle, p, shaft, opt).ok());
}

// Noise sigma per axis (so sigma along any normal): a plane's offset has the standard
// error sigma / sqrt(n) and its tilt sigma / (sqrt(n) * spread); a cylinder or circle
// radius from a part of the round about sigma / sqrt(n) times a conditioning factor of a
// few (120 degrees of arc: ~2; a full circle: ~1). Each bound is 4 standard errors.
TEST(FeatureFits, NoisyPlaneCylinderCircleWithinTheNoise) {
  std::mt19937 rng(7);
  const double sigma = 0.02;
  std::normal_distribution<double> g(0, sigma);
  auto noise = [&] { return DrawVector3(g, rng); };

  const Eigen::Vector3d n = Eigen::Vector3d(0.1, 0.2, 1).normalized();
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j) p.push_back((10.0 * i - 30) * u + (10.0 * j - 30) * v + noise());
  FeatureFitOptions opt;
  opt.plane_stylus_side = n;
  Result<Feature> f = FitFeature(FeatureKind::kPlane, p, {}, opt);
  ASSERT_TRUE(f.ok());
  const double spread = 20;  // RMS of 7 values 10 mm apart
  EXPECT_LT(std::abs(n.dot(f->point)), 4 * sigma / std::sqrt(49.0));
  EXPECT_LT(std::acos(std::min(1.0, f->direction.dot(n))), 4 * sigma / (7 * spread));
  EXPECT_NEAR(f->rms_mm, sigma, 0.3 * sigma);

  const Eigen::Vector3d a = Eigen::Vector3d(0.2, 1, 0.1).normalized();
  const Eigen::Vector3d au = a.unitOrthogonal(), av = a.cross(au);
  const double R = 30;
  p.clear();
  std::vector<Eigen::Vector3d> shaft;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      const double ang = (-60 + 120.0 * j / 7) * M_PI / 180;
      const Eigen::Vector3d radial = std::cos(ang) * au + std::sin(ang) * av;
      p.push_back((10.0 * i - 35) * a + (R + kTipR) * radial + noise());
      shaft.push_back(radial);
    }
  opt = FeatureFitOptions();
  opt.tip_radius_mm = kTipR;
  f = FitFeature(FeatureKind::kCylinder, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_NEAR(f->radius_mm, R, 4 * 2 * sigma / std::sqrt(64.0));
  EXPECT_NEAR(std::abs(f->direction.dot(a)), 1, 1e-5);

  p.clear();
  shaft.clear();
  for (int k = 0; k < 16; ++k) {
    const double ang = 2 * M_PI * k / 16;
    const Eigen::Vector3d radial = std::cos(ang) * au + std::sin(ang) * av;
    p.push_back(Eigen::Vector3d(5, 5, 5) + (R + kTipR) * radial + noise());
    shaft.push_back((a + radial).normalized());
  }
  f = FitFeature(FeatureKind::kCircle, p, shaft, opt);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_NEAR(f->radius_mm, R, 4 * sigma / std::sqrt(16.0));
  EXPECT_LT((f->point - Eigen::Vector3d(5, 5, 5)).norm(), 4 * sigma * std::sqrt(2.0 / 16));
  EXPECT_TRUE(f->stylus_outside);
}

TEST(FeatureFits, RefusesTooFewAndDegeneratePoints) {
  std::vector<Eigen::Vector3d> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_EQ(FitFeature(FeatureKind::kSphere, p, {}).status().code(), StatusCode::kInvalidArgument);
  p.push_back({1, 1, 0});
  Result<Feature> f = FitFeature(FeatureKind::kSphere, p, {});
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("coplanar"), std::string::npos);
  EXPECT_FALSE(FitFeature(FeatureKind::kPlane, {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {}).ok());
  EXPECT_FALSE(ParseFeatureKind("cone").ok());
}

TEST(FeatureFits, RelationsAsACmmReportsThem) {
  // Two faces of a 30 mm gauge block (parallel, facing away from each other), a side
  // face at 90 degrees, a sphere 12 mm above the top face.
  Feature top, bottom, side, ball;
  top.kind = bottom.kind = side.kind = FeatureKind::kPlane;
  top.point = {0, 0, 30};
  top.direction = {0, 0, 1};
  bottom.point = {5, 5, 0};
  bottom.direction = {0, 0, -1};
  side.point = {20, 0, 15};
  side.direction = {1, 0, 0};
  ball.kind = FeatureKind::kSphere;
  ball.point = {3, 4, 42};
  FeatureRelation r = RelateFeatures(top, bottom);
  EXPECT_EQ(r.what, "plane-plane");
  EXPECT_NEAR(*r.distance_mm, 30, 1e-12);
  EXPECT_NEAR(*r.angle_deg, 0, 1e-9);
  r = RelateFeatures(top, side);
  EXPECT_NEAR(*r.angle_deg, 90, 1e-9);
  EXPECT_FALSE(r.distance_mm.has_value());
  r = RelateFeatures(top, ball);
  EXPECT_EQ(r.what, "point-plane");
  EXPECT_NEAR(*r.distance_mm, 12, 1e-12);
  Feature ball2 = ball;
  ball2.point = {3, 4 + 50, 42};
  EXPECT_NEAR(*RelateFeatures(ball, ball2).distance_mm, 50, 1e-12);
  // Two parallel cylinders 80 mm apart, and a skew pair.
  Feature c1, c2;
  c1.kind = c2.kind = FeatureKind::kCylinder;
  c1.point = {0, 0, 0};
  c1.direction = {1, 0, 0};
  c2.point = {10, 0, 80};
  c2.direction = {-1, 0, 0};
  EXPECT_NEAR(*RelateFeatures(c1, c2).distance_mm, 80, 1e-12);
  c2.direction = {0, 1, 0};
  r = RelateFeatures(c1, c2);
  EXPECT_NEAR(*r.distance_mm, 80, 1e-12);
  EXPECT_NEAR(*r.angle_deg, 90, 1e-9);
}

}  // namespace
}  // namespace ocelli
