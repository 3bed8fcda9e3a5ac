#include "ocelli/recon/triangulate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "ocelli/sim/synthetic.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

TEST(CameraProjector, MatchesCameraProjectionAndJacobian) {
  std::mt19937_64 rng(7);
  const Rig rig = MakeRandomRig(12, SyntheticRigOptions{}, &rng);
  const auto projectors = MakeProjectors(rig);
  const Eigen::Vector3d X(40, -25, 60);
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    Eigen::Vector2d uv;
    Matrix23d J;
    ASSERT_TRUE(projectors[i].ProjectWithJacobian(X, &uv, &J));
    EXPECT_LT((uv - *rig.cameras[i].ImgFromWorld(X)).norm(), 1e-9);
    EXPECT_LT((J - rig.cameras[i].ImgFromWorldJacobian(X)).norm(), 1e-9);
    const Ray3d a = projectors[i].WorldRay(uv), b = rig.cameras[i].WorldRayFromImg(uv);
    EXPECT_LT((a.origin - b.origin).norm(), 1e-9);
    EXPECT_LT((a.direction - b.direction).norm(), 1e-12);
    EXPECT_LT(RayPointDistance(a, X), 1e-6);
  }
  // The hand-written Jacobians of the pinhole and OpenCV models against the Jets of
  // Camera::ImgFromWorldJacobian, with every OpenCV coefficient non-zero and points off
  // the axis (where the tangential and higher radial terms matter).
  for (const CameraModelId model : {CameraModelId::kPinhole, CameraModelId::kOpenCV}) {
    Rig r = rig;
    for (Camera& c : r.cameras) {
      const double fx = c.params[0], fy = c.params[1];
      c.model_id = model;
      c.params = model == CameraModelId::kPinhole
                     ? std::vector<double>{fx, fy * 1.01, 321.5, 238.25}
                     : std::vector<double>{fx,   fy * 1.01, 321.5,   238.25, -0.28,
                                           0.11, 0.0012,    -0.0007, -0.021};
    }
    const auto proj = MakeProjectors(r);
    for (const Eigen::Vector3d& P :
         {Eigen::Vector3d(40, -25, 60), Eigen::Vector3d(-300, 250, 120)}) {
      for (size_t i = 0; i < r.cameras.size(); ++i) {
        Eigen::Vector2d uv;
        Matrix23d J;
        if (!r.cameras[i].ImgFromWorld(P)) continue;
        ASSERT_TRUE(proj[i].ProjectWithJacobian(P, &uv, &J));
        EXPECT_LT((uv - *r.cameras[i].ImgFromWorld(P)).norm(), 1e-9);
        const Matrix23d jets = r.cameras[i].ImgFromWorldJacobian(P);
        EXPECT_LT((J - jets).norm(), 1e-12 * (1 + jets.norm())) << CameraModelName(model);
      }
    }
  }
}

TEST(TriangulatePoint, ExactWithDistortionAndDegenerate) {
  SyntheticRigOptions o;
  o.k1 = -0.25;  // strong barrel distortion: the DLT must work on undistorted coordinates
  const Rig rig = MakeRingRig(o);
  const Eigen::Vector3d X(80, -60, 50);
  std::vector<int> idx = {0, 1, 2, 3};
  std::vector<Eigen::Vector2d> uv;
  for (int i : idx) uv.push_back(*rig.cameras[i].ImgFromWorld(X));
  const auto r = TriangulatePoint(rig, idx, uv, TriangulationOptions{});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_LT((r->p_linear - X).norm(), 1e-7);
  EXPECT_LT((r->p_in_world - X).norm(), 1e-7);
  EXPECT_LT(r->rms_px, 1e-8);
  EXPECT_EQ(r->n_views, 4);
  // One view: degenerate, not garbage.
  const auto one = TriangulatePoint(rig, std::span(idx).first(1), std::span(uv).first(1),
                                    TriangulationOptions{});
  EXPECT_EQ(one.status().code(), StatusCode::kDegenerate);
  // The same camera twice: one centre, a rank-deficient system.
  std::vector<int> twice = {1, 1};
  std::vector<Eigen::Vector2d> uv2 = {uv[1], uv[1]};
  EXPECT_EQ(TriangulatePoint(rig, twice, uv2, TriangulationOptions{}).status().code(),
            StatusCode::kDegenerate);
}

// The distorted 8-camera ring of the LM-start tests.
Rig DistortedRing() {
  SyntheticRigOptions o;
  o.num_cameras = 8;
  o.k1 = -0.2;
  return MakeRingRig(o);
}

// A point seen by the first 2-8 cameras (their number drawn) with Gaussian pixel noise;
// false if a camera does not see it.
bool ObserveWithNoise(const Rig& rig, const std::vector<CameraProjector>& projectors,
                      const Eigen::Vector3d& X, double noise_px, std::mt19937_64* rng,
                      std::vector<const CameraProjector*>* views,
                      std::vector<Eigen::Vector2d>* uv) {
  std::normal_distribution<double> noise(0.0, noise_px);
  views->clear();
  uv->clear();
  const int n = 2 + static_cast<int>((*rng)() % 7);
  for (int i = 0; i < n; ++i) {
    const auto p = rig.cameras[i].ImgFromWorld(X);
    if (!p) return false;
    views->push_back(&projectors[i]);
    uv->push_back(*p + DrawVector2(noise, *rng));
  }
  return true;
}

// LM's start does not change its result: from the DLT (the papers' LS + LM) and from
// the point nearest to the rays it reaches the same minimum of the reprojection error,
// 2,000 noisy points on random subsets of 2-8 cameras of a distorted ring. Ground truth:
// the DLT-started LM; the tolerance is 100x LM's step tolerance at these distances.
TEST(TriangulatePoint, LmFromTheRaysEqualsLmFromTheDlt) {
  const Rig rig = DistortedRing();
  const std::vector<CameraProjector> projectors = MakeProjectors(rig);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-150.0, 150.0);
  TriangulationOptions from_dlt, from_rays;
  from_dlt.lm_start = TriangulationOptions::LmStart::kDlt;
  from_rays.lm_start = TriangulationOptions::LmStart::kRays;
  double worst = 0;
  int compared = 0;
  std::vector<const CameraProjector*> views;
  std::vector<Eigen::Vector2d> uv;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d X = DrawVector3(u, rng);
    ASSERT_TRUE(ObserveWithNoise(rig, projectors, X, 0.5, &rng, &views, &uv));
    const auto a = TriangulatePoint(views, uv, from_dlt);
    const auto b = TriangulatePoint(views, uv, from_rays);
    ASSERT_EQ(a.ok(), b.ok()) << k;
    if (!a.ok()) continue;
    worst = std::max(worst, (a->p_in_world - b->p_in_world).norm());
    EXPECT_NEAR(a->rms_px, b->rms_px, 1e-9);
    ++compared;
  }
  EXPECT_EQ(compared, 2000);
  EXPECT_LT(worst, 1e-4) << "mm";
  RecordProperty("worst_difference_mm", std::to_string(worst));
}

// A start given by the caller (here the true point moved by up to 20 mm, farther than
// any p(M) the correspondence accepts) reaches the same minimum as the rays' start, and
// the worst view reported is the view whose reprojection error is largest, with that
// error: the reconstructor rejects outliers from these two without projecting again.
// Ground truth: the rays' LM, and every view projected independently at the solution.
TEST(TriangulatePoint, AGivenStartReachesTheSameMinimumAndNamesTheWorstView) {
  const Rig rig = DistortedRing();
  const std::vector<CameraProjector> projectors = MakeProjectors(rig);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-150.0, 150.0), off(-20.0, 20.0);
  const TriangulationOptions options;
  double worst_point = 0, worst_e2 = 0;  // mm, px
  int compared = 0, named = 0;
  std::vector<const CameraProjector*> views;
  std::vector<Eigen::Vector2d> uv, xy;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d X = DrawVector3(u, rng);
    ASSERT_TRUE(ObserveWithNoise(rig, projectors, X, 0.5, &rng, &views, &uv));
    const int n = static_cast<int>(uv.size());
    if (k % 2 == 0) uv[rng() % n] += Eigen::Vector2d(6.0, -4.0);  // an outlier now and then
    xy.clear();
    for (int i = 0; i < n; ++i) xy.push_back(rig.cameras[i].CamFromImg(uv[i]));
    const Eigen::Vector3d start = X + DrawVector3(off, rng);
    const auto a = TriangulatePoint(views, uv, xy, options);
    const auto b = TriangulatePoint(views, uv, xy, options, &start);
    ASSERT_EQ(a.ok(), b.ok()) << k;
    if (!a.ok()) continue;
    worst_point = std::max(worst_point, (a->p_in_world - b->p_in_world).norm());
    EXPECT_NEAR(a->rms_px, b->rms_px, 1e-9);
    EXPECT_EQ(b->p_linear, start);
    ++compared;
    // The worst view, checked against every view projected at the solution.
    int worst_view = -1;
    double e2_max = -1;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d p;
      ASSERT_TRUE(views[i]->Project(b->p_in_world, &p));
      const double e2 = (p - uv[i]).squaredNorm();
      if (e2 > e2_max) {
        e2_max = e2;
        worst_view = i;
      }
    }
    worst_e2 = std::max(worst_e2, std::abs(std::sqrt(b->worst_sq_error_px2) - std::sqrt(e2_max)));
    named += b->worst_view == worst_view ? 1 : 0;
  }
  EXPECT_EQ(compared, 2000);
  EXPECT_LT(worst_point, 1e-4) << "mm";
  // Equal but for the last step, below the tolerance and taken without projecting
  // again (under 1e-5 mm, so about 1e-5 px at ~1 px/mm).
  EXPECT_LT(worst_e2, 1e-4) << "px";
  EXPECT_EQ(named, compared);
  RecordProperty("worst_difference_mm", std::to_string(worst_point));
}

// The bound: with injected Gaussian noise sigma, 10,000 random points and 2-8
// cameras on random rigs, the LM estimate's mean squared error matches the mean trace
// of the Cramer-Rao bound (sum J^T J / sigma^2)^-1 at the true points within 5 % in
// RMSE; the ratio for the DLT is reported. Ground truth: the points themselves.
TEST(TriangulatePoint, LmAttainsCramerRaoBound) {
  constexpr int kPoints = 10000;
  constexpr double kSigmaPx = 0.5;
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> u(-150.0, 150.0);
  std::uniform_int_distribution<int> ncam(2, 8);
  std::normal_distribution<double> noise(0.0, kSigmaPx);
  double sq_lm = 0, sq_dlt = 0, trace_crb = 0;
  std::array<double, 9> sq_lm_n{}, trace_n{}, count_n{};
  int failures = 0;
  int narrow = 0;
  TriangulationOptions options;
  options.sigma_px = kSigmaPx;
  TriangulationOptions dlt_only = options;
  dlt_only.refine_lm = false;
  int done = 0;
  while (done < kPoints) {
    const int n = ncam(rng);
    const Rig rig = MakeRandomRig(n, SyntheticRigOptions{}, &rng);
    const auto projectors = MakeProjectors(rig);
    std::vector<const CameraProjector*> views;
    for (const auto& p : projectors) views.push_back(&p);
    // One point per rig (so the average runs over rigs); it must be in every image.
    for (int k = 0; k < 1 && done < kPoints; ++k) {
      const Eigen::Vector3d X = DrawVector3(u, rng);
      std::vector<Eigen::Vector2d> uv;
      bool visible = true;
      for (const Camera& c : rig.cameras) {
        const auto p = c.ImgFromWorld(X);
        if (!p || !c.InImage(*p)) {
          visible = false;
          break;
        }
        uv.push_back(*p + DrawVector2(noise, rng));
      }
      if (!visible) continue;
      // A rig that triangulates at all: some pair of rays at 20..160 degrees. Below that
      // the depth error is so large that the problem is not in the linear regime the
      // Cramer-Rao bound describes (ML is then biased and heavy-tailed).
      double max_sin_angle = 0;
      for (int a = 0; a < n; ++a) {
        for (int b = a + 1; b < n; ++b) {
          const Eigen::Vector3d da = (X - projectors[a].center_in_world()).normalized();
          const Eigen::Vector3d db = (X - projectors[b].center_in_world()).normalized();
          max_sin_angle = std::max(max_sin_angle, da.cross(db).norm());
        }
      }
      if (max_sin_angle < std::sin(20.0 * M_PI / 180.0)) {
        ++narrow;
        continue;
      }
      const auto crb = PointCramerRaoBound(views, X, kSigmaPx);
      ASSERT_TRUE(crb.has_value());
      const auto lm = TriangulatePoint(views, uv, options);
      const auto dlt = TriangulatePoint(views, uv, dlt_only);
      if (!lm.ok() || !dlt.ok()) {
        ++failures;
        continue;
      }
      const double e_lm = (lm->p_in_world - X).squaredNorm();
      sq_lm += e_lm;
      sq_dlt += (dlt->p_in_world - X).squaredNorm();
      trace_crb += crb->trace();
      sq_lm_n[n] += e_lm;
      trace_n[n] += crb->trace();
      count_n[n] += 1;
      ++done;
    }
  }
  const double ratio_lm = std::sqrt(sq_lm / trace_crb);
  const double ratio_dlt = std::sqrt(sq_dlt / trace_crb);
  std::printf(
      "sigma %.2f px, %d points: RMSE/CRB  LM %.4f  DLT %.4f  (CRB RMS %.4f mm), %d failed, %d "
      "narrow "
      "draws skipped\n",
      kSigmaPx, done, ratio_lm, ratio_dlt, std::sqrt(trace_crb / done), failures, narrow);
  for (int n = 2; n <= 8; ++n) {
    std::printf("  %d cameras: %5.0f points, LM RMSE %.4f mm, CRB %.4f mm, ratio %.4f\n", n,
                count_n[n], std::sqrt(sq_lm_n[n] / count_n[n]), std::sqrt(trace_n[n] / count_n[n]),
                std::sqrt(sq_lm_n[n] / trace_n[n]));
  }
  for (int n = 2; n <= 8; ++n) {
    // ~1,400 points each: the RMSE ratio's sampling error is ~1.2 %.
    EXPECT_NEAR(std::sqrt(sq_lm_n[n] / trace_n[n]), 1.0, 0.06) << n << " cameras";
  }
  EXPECT_EQ(failures, 0);
  EXPECT_NEAR(ratio_lm, 1.0, 0.05);
  EXPECT_GE(ratio_dlt, ratio_lm - 0.01);  // the linear estimate is not better than ML
}

}  // namespace
}  // namespace ocelli
