// Detector tests on frames rendered by the simulator (sim/render.h). Ground truth per
// sphere (synthetic.h): its projected centre (the camera model applied to the 3-D
// centre) and its silhouette's area centroid (the exact cone integral of
// sphere_center.h, itself checked here against the analytic pinhole conic).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "ocelli/camera/rig.h"
#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/ellipse_fit.h"
#include "ocelli/detect/frame_set_detector.h"
#include "ocelli/detect/hough_detector.h"
#include "ocelli/detect/row_moments.h"
#include "ocelli/detect/sphere_center.h"
#include "ocelli/sim/synthetic.h"
#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

// The replacement operator new/delete below pair malloc and free themselves; GCC cannot
// see that through inlined allocators.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Counts heap allocations, to check that the fast detector allocates nothing per frame
// after warm-up.
static std::atomic<int64_t> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace ocelli {
namespace {

struct Score {
  int truths = 0, matched = 0, false_pos = 0, clipped = 0;
  double se = 0;
  int n_err = 0;
  double Rmse() const { return std::sqrt(se / std::max(n_err, 1)); }
  double Recall() const { return truths ? double(matched) / truths : 0; }
};

// Matches detections to truth (nearest within 2 px). With `correct`, detections get the
// sphere-centre correction and are compared with the projected centres, otherwise
// with the silhouette centroids.
Score Evaluate(SphereDetector& det, const Camera& cam, const std::vector<SyntheticFrame>& frames,
               bool correct, double radius_mm) {
  Score s;
  std::vector<Detection> out;
  for (const SyntheticFrame& f : frames) {
    det.Detect(f.image, &out);
    if (correct) CorrectSphereCenters(cam, radius_mm, &out);
    std::vector<bool> used(out.size(), false);
    for (const SyntheticSphere& t : f.spheres) {
      ++s.truths;
      const Eigen::Vector2d truth = correct ? t.projected_center_px : t.silhouette.centroid_px;
      int best = -1;
      double bd = 2.0;
      for (size_t k = 0; k < out.size(); ++k) {
        const double d = (out[k].uv_px - truth).norm();
        if (d < bd && !used[k]) {
          bd = d;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      used[best] = true;
      ++s.matched;
      if (out[best].clipped) ++s.clipped;
      s.se += bd * bd;
      ++s.n_err;
    }
    for (bool u : used) s.false_pos += u ? 0 : 1;
  }
  return s;
}

// The standard test set: noise sigma = 2, radii 4-25 px, 3 spheres a frame, the
// papers' camera with mild distortion. 300 frames = 900 spheres.
const std::vector<SyntheticFrame>& StandardFrames(Camera* cam) {
  static SyntheticFramesOptions o;
  static const Camera c = SyntheticCamera(o);
  static const std::vector<SyntheticFrame> frames = RenderSyntheticFrames(c, o, 300);
  *cam = c;
  return frames;
}

// CPU time of the calling thread, s (the machine may be shared: wall time would count
// the others' work too).
double ThreadSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

BlobDetectorOptions StandardBlobOptions() {
  BlobDetectorOptions o;
  o.min_radius_px = 3;
  o.max_radius_px = 27;
  return o;
}

TEST(BlobDetector, AccuracyRecallAndFalseDetectionsOnRenderedFrames) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  BlobDetector det(StandardBlobOptions());
  const Score raw = Evaluate(det, cam, frames, false, 10);
  const Score cor = Evaluate(det, cam, frames, true, 10);
  std::printf(
      "fast: recall %d/%d, false %d in %zu frames, rmse vs silhouette %.4f px, "
      "corrected vs projected centre %.4f px\n",
      cor.matched, cor.truths, cor.false_pos, frames.size(), raw.Rmse(), cor.Rmse());
  EXPECT_GE(cor.Recall(), 0.999);
  // <= 1 false detection per 1000 frames: none in 300.
  EXPECT_EQ(cor.false_pos, 0);
  EXPECT_EQ(cor.clipped, 0);
  EXPECT_LE(cor.Rmse(), 0.05);
  EXPECT_LE(raw.Rmse(), 0.05);
}

TEST(BlobDetector, EllipseFitCentreIsSelectableAndAccurate) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  BlobDetectorOptions o = StandardBlobOptions();
  o.center_method = BlobCenterMethod::kEdgeEllipseFit;
  BlobDetector det(o);
  const std::vector<SyntheticFrame> sub(frames.begin(), frames.begin() + 100);
  const Score cor = Evaluate(det, cam, sub, true, 10);
  std::printf("fast/ellipse: recall %d/%d, corrected rmse %.4f px\n", cor.matched, cor.truths,
              cor.Rmse());
  EXPECT_GE(cor.Recall(), 0.999);
  EXPECT_LE(cor.Rmse(), 0.05);
}

// The lit-ball look (Lambertian, one light, 20 % ambient): the intensity centroid leans
// towards the light, the per-ray edge points + ellipse fit do not. Measured over the edge
// level (BlobDetectorOptions::edge_level), one pass of rays: 0.5 gives 0.091 px, 0.4 0.077,
// 0.3 0.065, 0.2 0.055, 0.1 0.046, 0.05 0.076 (noise); two passes (the second from the
// first's ellipse): 0.2 0.049 (the default), 0.1 0.047. The rim's steep last pixel (a
// Lambertian ball darkens towards its limb as cos theta) still pulls the points in.
TEST(BlobDetector, EllipseFitHandlesLitBalls) {
  SyntheticFramesOptions o;
  o.render.appearance = Appearance::kLitBall;
  o.seed = 11;
  const Camera cam = SyntheticCamera(o);
  const std::vector<SyntheticFrame> frames = RenderSyntheticFrames(cam, o, 60);
  BlobDetectorOptions bo = StandardBlobOptions();
  bo.center_method = BlobCenterMethod::kEdgeEllipseFit;
  bo = StandardBlobOptions();
  bo.center_method = BlobCenterMethod::kEdgeEllipseFit;
  BlobDetector det(bo);
  const Score s = Evaluate(det, cam, frames, false, 10);
  std::printf("lit ball, ellipse: recall %d/%d false %d rmse %.4f px\n", s.matched, s.truths,
              s.false_pos, s.Rmse());
  EXPECT_GE(s.Recall(), 0.999);
  EXPECT_EQ(s.false_pos, 0);
  EXPECT_LE(s.Rmse(), 0.07);
}

// The default (kAuto) picks the edge fit and the shaded-sphere fit for lit balls, the centroid
// for even discs.
// Two lit scenes: seed 5 holds balls of 3.6-4.3 px whose lean falls below the even disc's
// floor (there the edge fit decides); without that they kept their weighted centroids,
// 0.46-0.52 px off, and the scene's RMSE was 0.053 px.
TEST(BlobDetector, AutoCentreIsUnbiasedForLitAndRetroReflectiveBalls) {
  for (const uint64_t seed : {11, 5}) {
    SyntheticFramesOptions o;
    o.render.appearance = Appearance::kLitBall;
    o.seed = seed;
    const Camera cam = SyntheticCamera(o);
    const std::vector<SyntheticFrame> lit = RenderSyntheticFrames(cam, o, 60);
    BlobDetectorOptions bo = StandardBlobOptions();
    ASSERT_EQ(bo.center_method, BlobCenterMethod::kAuto);
    BlobDetector det(bo);
    const Score s = Evaluate(det, cam, lit, false, 10);
    bo.center_method = BlobCenterMethod::kWeightedCentroid;
    BlobDetector centroid(bo);
    const Score sc = Evaluate(centroid, cam, lit, false, 10);
    std::printf("lit ball (seed %d): auto rmse %.4f px, centroid %.4f px\n", static_cast<int>(seed),
                s.Rmse(), sc.Rmse());
    // Measured 0.013 px on both (the edge fit alone: 0.049; over seeds 1-20, 0.012-0.014).
    EXPECT_LE(s.Rmse(), 0.025) << "seed " << seed;
    EXPECT_GT(sc.Rmse(), 0.5);
  }

  Camera rcam;
  const auto& frames = StandardFrames(&rcam);
  const std::vector<SyntheticFrame> sub(frames.begin(), frames.begin() + 100);
  BlobDetectorOptions ro = StandardBlobOptions();
  BlobDetector rauto(ro);
  ro.center_method = BlobCenterMethod::kWeightedCentroid;
  BlobDetector rcen(ro);
  const Score a = Evaluate(rauto, rcam, sub, true, 10);
  const Score c = Evaluate(rcen, rcam, sub, true, 10);
  std::printf("retro-reflective: auto rmse %.4f px, centroid %.4f px\n", a.Rmse(), c.Rmse());
  EXPECT_LE(a.Rmse(), c.Rmse() * 1.05 + 1e-4);
}

// The shaded-sphere fit (kAuto's refinement of the edge fit for unevenly lit blobs)
// against rendered lit balls with known silhouettes: single balls of image radius 8-14 px
// anywhere in the frame, noise sigma 2, under two lamps (the simulator's default, and one
// from the other side with more ambient light). Ground truth: each silhouette's area
// centroid (sphere_center.h), which the ellipse's centre estimates. The mean error over
// 120 balls is the bias (its standard error is about 0.001 px); the edge fit alone leans
// to the lit side.
TEST(BlobDetector, ShadedSphereFitRemovesTheLitSidesBias) {
  struct Lamp {
    Eigen::Vector3d light;
    double ambient;
  };
  for (const Lamp& lamp :
       {Lamp{Eigen::Vector3d(-0.4, -0.5, -1), 0.2}, Lamp{Eigen::Vector3d(0.6, -0.2, -1), 0.35}}) {
    SyntheticFramesOptions o;
    const Camera cam = SyntheticCamera(o);
    RenderOptions ro;
    ro.appearance = Appearance::kLitBall;
    ro.light_in_cam = lamp.light;
    ro.ambient = lamp.ambient;
    ro.noise_sigma = 2;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uu(40, o.width - 41), uv(40, o.height - 41), ur(8, 14);
    BlobDetectorOptions bo = StandardBlobOptions();
    BlobDetector shaded(bo);
    bo.shading_fit_iterations = 0;
    BlobDetector edge(bo);
    Eigen::Vector2d sum_s = Eigen::Vector2d::Zero(), sum_e = Eigen::Vector2d::Zero();
    double se_s = 0, se_e = 0, t_s = 0, t_e = 0;
    const double R = 10;
    const int n = 120;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d xy = cam.CamFromImg(DrawVectors2(uu, uv, rng));
      const double D = o.focal_px * R / ur(rng);
      const Eigen::Vector3d c = D * Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
      const SyntheticFrame f = RenderSyntheticFrame(cam, {c}, R, ro, &rng);
      const Eigen::Vector2d truth = f.spheres[0].silhouette.centroid_px;
      std::vector<Detection> ds, de;
      // CPU time over 5 runs each, the image in cache.
      edge.Detect(f.image, &de);
      const double t0 = ThreadSeconds();
      for (int k = 0; k < 5; ++k) edge.Detect(f.image, &de);
      const double t1 = ThreadSeconds();
      for (int k = 0; k < 5; ++k) shaded.Detect(f.image, &ds);
      const double t2 = ThreadSeconds();
      t_e += 1e6 / 5 * (t1 - t0);
      t_s += 1e6 / 5 * (t2 - t1);
      ASSERT_EQ(ds.size(), 1u);
      ASSERT_EQ(de.size(), 1u);
      sum_s += ds[0].uv_px - truth;
      sum_e += de[0].uv_px - truth;
      se_s += (ds[0].uv_px - truth).squaredNorm();
      se_e += (de[0].uv_px - truth).squaredNorm();
    }
    const Eigen::Vector2d bias_s = sum_s / n, bias_e = sum_e / n;
    std::printf(
        "lamp (%.1f, %.1f, %.1f) ambient %.2f: shaded fit bias (%.4f, %.4f) rmse %.4f px, "
        "edge fit bias (%.4f, %.4f) rmse %.4f px; %.0f vs %.0f us a frame\n",
        lamp.light.x(), lamp.light.y(), lamp.light.z(), lamp.ambient, bias_s.x(), bias_s.y(),
        std::sqrt(se_s / n), bias_e.x(), bias_e.y(), std::sqrt(se_e / n), t_s / n, t_e / n);
    // Measured: 0.0034 and 0.0032 px (the fit's remaining lean to the light), rmse 0.012
    // and 0.010 px against the edge fit's 0.039 and 0.029.
    EXPECT_LE(bias_s.norm(), 0.005);
    EXPECT_LE(std::sqrt(se_s / n), 0.015);
    EXPECT_LT(std::sqrt(se_s / n), 0.6 * std::sqrt(se_e / n));
  }
}

TEST(HoughDetector, AccuracyAndRecallOnRenderedFrames) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  HoughDetectorOptions o;
  o.min_radius_px = 3;
  o.max_radius_px = 27;
  HoughDetector det(o);
  const std::vector<SyntheticFrame> sub(frames.begin(), frames.begin() + 100);
  const Score cor = Evaluate(det, cam, sub, true, 10);
  std::printf("hough (CHT): recall %d/%d, false %d, corrected rmse %.4f px\n", cor.matched,
              cor.truths, cor.false_pos, cor.Rmse());
  EXPECT_GE(cor.Recall(), 0.99);
  EXPECT_LE(cor.false_pos, 1);
  EXPECT_LE(cor.Rmse(), 0.1);
}

// Truth: the analytic image conic of a sphere in a pinhole camera, C = K^-T Q K^-1 with
// Q = c c^T - (|c|^2 - R^2) I (the tangent cone); its centre is -A^-1 b.
Eigen::Vector2d AnalyticEllipseCentre(const Camera& cam, const Eigen::Vector3d& c, double r) {
  const Eigen::Matrix3d K = cam.CalibrationMatrix();
  const Eigen::Matrix3d Q =
      c * c.transpose() - (c.squaredNorm() - r * r) * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Kinv = K.inverse();
  const Eigen::Matrix3d C = Kinv.transpose() * Q * Kinv;
  return -C.topLeftCorner<2, 2>().inverse() * C.topRightCorner<2, 1>();
}

// The papers' rig: 640x480, f = 1190 px, a 20 mm sphere at 1.2 m seen in the image corner.
TEST(SphereCenter, CornerBiasOfThePapersRigIsRemovedExactly) {
  SyntheticFramesOptions o;
  o.distortion = false;
  const Camera pinhole = SyntheticCamera(o);
  o.distortion = true;
  const Camera distorted = SyntheticCamera(o);
  const double R = 10, D = 1200;
  for (const Camera* cam : {&pinhole, &distorted}) {
    for (const Eigen::Vector2d& corner : {Eigen::Vector2d(15, 15), Eigen::Vector2d(624, 15),
                                          Eigen::Vector2d(15, 464), Eigen::Vector2d(624, 464)}) {
      const Eigen::Vector2d xy = cam->CamFromImg(corner);
      const Eigen::Vector3d c = D * Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
      const Eigen::Vector2d proj = cam->ImgFromCam(c);
      const auto sil = ProjectSphereSilhouette(*cam, c, R);
      ASSERT_TRUE(sil.has_value());
      const double raw_bias = (sil->centroid_px - proj).norm();
      if (cam == &pinhole) {
        // The Green-integral silhouette centroid is the analytic conic's centre.
        EXPECT_LT((sil->centroid_px - AnalyticEllipseCentre(*cam, c, R)).norm(), 1e-7);
        EXPECT_GT(raw_bias, 0.025);  // the bias is real: about 0.03 px at the corner
      }
      EXPECT_GT(raw_bias, 0.01);
      const Result<SphereCenterResult> r =
          CorrectSphereCenter(*cam, R, sil->centroid_px, sil->radius_px);
      ASSERT_TRUE(r.ok()) << r.status().message();
      EXPECT_LT((r->uv_px - proj).norm(), 1e-6) << "raw bias " << raw_bias;
      EXPECT_FALSE(r->newton);  // the chord iteration converged
      EXPECT_LE(r->iterations, 5);
      SphereCenterOptions newton;
      newton.chord_first = false;
      const Result<SphereCenterResult> n =
          CorrectSphereCenter(*cam, R, sil->centroid_px, sil->radius_px, newton);
      ASSERT_TRUE(n.ok());
      EXPECT_LT((n->uv_px - r->uv_px).norm(), 1e-8);  // one solution, two solvers
      EXPECT_NEAR(r->distance_mm, D, 1e-3);
      std::printf("%s corner (%.0f, %.0f): raw bias %.4f px, after correction %.1e px\n",
                  cam == &pinhole ? "pinhole" : "distorted", corner.x(), corner.y(), raw_bias,
                  (r->uv_px - proj).norm());
    }
  }
}

// On rendered, noisy frames: the mean error at each image corner after detection and
// correction (the residual bias) is <= 0.005 px, where the uncorrected mean is > 0.01.
// Positions jitter by +-3 px so pixel-phase errors average out and only bias remains.
TEST(SphereCenter, ResidualBiasAtImageCornersOnRenderedFrames) {
  SyntheticFramesOptions o;
  const Camera cam = SyntheticCamera(o);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jit(-3.0, 3.0);
  RenderOptions ro;
  ro.noise_sigma = 2;
  const double R = 10, D = 1200;
  BlobDetector det(StandardBlobOptions());
  for (int corner = 0; corner < 4; ++corner) {
    Eigen::Vector2d sum_raw = Eigen::Vector2d::Zero(), sum_cor = Eigen::Vector2d::Zero();
    int n = 0;
    for (int i = 0; i < 60; ++i) {
      const double u = (corner % 2 ? o.width - 1 - 20 : 20) + jit(rng);
      const double v = (corner / 2 ? o.height - 1 - 20 : 20) + jit(rng);
      const Eigen::Vector2d xy = cam.CamFromImg(Eigen::Vector2d(u, v));
      const Eigen::Vector3d c = D * Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
      const SyntheticFrame f = RenderSyntheticFrame(cam, {c}, R, ro, &rng);
      std::vector<Detection> d;
      det.Detect(f.image, &d);
      ASSERT_EQ(d.size(), 1u);
      ASSERT_FALSE(d[0].clipped);
      const Eigen::Vector2d p = f.spheres[0].projected_center_px;
      sum_raw += d[0].uv_px - p;
      ASSERT_EQ(CorrectSphereCenters(cam, R, &d), 1);
      sum_cor += d[0].uv_px - p;
      ++n;
    }
    const Eigen::Vector2d raw = sum_raw / n, cor = sum_cor / n;
    std::printf("corner %d: mean error raw (%.4f, %.4f) px, corrected (%.4f, %.4f) px\n", corner,
                raw.x(), raw.y(), cor.x(), cor.y());
    EXPECT_GT(raw.norm(), 0.01);
    EXPECT_LE(cor.norm(), 0.005);
  }
}

TEST(BlobDetector, FlagsSpheresClippedByTheBorder) {
  SyntheticFramesOptions o;
  const Camera cam = SyntheticCamera(o);
  RenderOptions ro;
  ro.noise_sigma = 2;
  std::mt19937_64 rng(3);
  const double R = 10, D = 600;  // ~20 px radius
  auto centre_at = [&](double u, double v) {
    const Eigen::Vector2d xy = cam.CamFromImg(Eigen::Vector2d(u, v));
    return Eigen::Vector3d(D * Eigen::Vector3d(xy.x(), xy.y(), 1).normalized());
  };
  // Half outside the left border, a third outside the bottom, and one fully inside.
  const SyntheticFrame f = RenderSyntheticFrame(
      cam, {centre_at(2, 200), centre_at(300, 472), centre_at(320, 150)}, R, ro, &rng);
  BlobDetector det(StandardBlobOptions());
  std::vector<Detection> d;
  det.Detect(f.image, &d);
  int clipped = 0, clean = 0;
  for (const Detection& x : d) {
    if (x.clipped) {
      ++clipped;
    } else {
      ++clean;
      EXPECT_LT((x.uv_px - f.spheres[2].silhouette.centroid_px).norm(), 0.05);
    }
  }
  EXPECT_EQ(clipped, 2);
  EXPECT_EQ(clean, 1);
  // Dropped on request.
  BlobDetectorOptions no = StandardBlobOptions();
  no.report_clipped = false;
  BlobDetector det2(no);
  det2.Detect(f.image, &d);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_FALSE(d[0].clipped);
}

TEST(BlobDetector, FlagsTouchingSpheresAsMerged) {
  SyntheticFramesOptions o;
  const Camera cam = SyntheticCamera(o);
  RenderOptions ro;
  ro.noise_sigma = 2;
  std::mt19937_64 rng(5);
  // Two 20 mm spheres 20.5 mm apart at 1 m (about 12 px radius, touching images), and
  // one alone.
  const Eigen::Vector3d a(-10.25, 0, 1000), b(10.25, 0, 1000), c(150, 80, 1000);
  const SyntheticFrame f = RenderSyntheticFrame(cam, {a, b, c}, 10, ro, &rng);
  BlobDetector det(StandardBlobOptions());
  std::vector<Detection> d;
  det.Detect(f.image, &d);
  ASSERT_EQ(d.size(), 2u);
  int merged = 0;
  for (const Detection& x : d) {
    if (x.merged) {
      ++merged;
      const Eigen::Vector2d mid =
          0.5 * (f.spheres[0].projected_center_px + f.spheres[1].projected_center_px);
      EXPECT_LT((x.uv_px - mid).norm(), 1.0);
      EXPECT_LT(x.score, 0.5);
    } else {
      EXPECT_LT((x.uv_px - f.spheres[2].silhouette.centroid_px).norm(), 0.05);
    }
  }
  EXPECT_EQ(merged, 1);
}

TEST(BlobDetector, RejectsShapesThatAreNotSpheres) {
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(12));
  cv::rectangle(img, cv::Rect(100, 100, 80, 4), cv::Scalar(230), cv::FILLED);    // a bar
  cv::rectangle(img, cv::Rect(300, 300, 2, 2), cv::Scalar(230), cv::FILLED);     // a speck
  cv::rectangle(img, cv::Rect(400, 50, 150, 150), cv::Scalar(230), cv::FILLED);  // too big
  cv::circle(img, cv::Point(500, 400), 10, cv::Scalar(230), cv::FILLED);         // a sphere
  BlobDetector det(StandardBlobOptions());
  std::vector<Detection> d;
  det.Detect(img, &d);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d[0].uv_px.x(), 500, 0.05);
  EXPECT_NEAR(d[0].uv_px.y(), 400, 0.05);
  EXPECT_NEAR(d[0].radius_px, 10.5, 0.5);
}

TEST(BlobDetector, ThresholdModes) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  const std::vector<SyntheticFrame> sub(frames.begin(), frames.begin() + 50);
  // Fixed threshold.
  BlobDetectorOptions fixed = StandardBlobOptions();
  fixed.threshold_mode = ThresholdMode::kFixed;
  fixed.fixed_threshold = 40;
  BlobDetector df(fixed);
  const Score sf = Evaluate(df, cam, sub, true, 10);
  EXPECT_GE(sf.Recall(), 0.999);
  EXPECT_LE(sf.Rmse(), 0.05);
  // Adaptive, on frames with a strong background ramp (vignetting-like: 12 .. 92 grey):
  // a global threshold set from the median would cut the bright side.
  std::vector<SyntheticFrame> ramp = sub;
  for (SyntheticFrame& f : ramp) {
    cv::Mat bg(f.image.size(), CV_8UC1);
    for (int x = 0; x < bg.cols; ++x) bg.col(x).setTo(cv::Scalar(80.0 * x / bg.cols));
    cv::Mat sum;
    cv::add(f.image, bg, sum);  // a new image: the shared frames stay as they are
    f.image = sum;
  }
  BlobDetectorOptions ad = StandardBlobOptions();
  ad.threshold_mode = ThresholdMode::kAdaptive;
  BlobDetector da(ad);
  const Score sa = Evaluate(da, cam, ramp, false, 10);
  EXPECT_GE(sa.Recall(), 0.999);
  EXPECT_LE(sa.Rmse(), 0.05);
  EXPECT_EQ(sa.false_pos, 0);
  BlobDetector dauto(StandardBlobOptions());
  const Score sg = Evaluate(dauto, cam, ramp, false, 10);
  EXPECT_GT(sg.false_pos + (sg.truths - sg.matched), sa.false_pos + (sa.truths - sa.matched));

  // Adaptive on a frame one tile wide (64 px) and a vertical ramp (20 .. 60 grey): each
  // tile row has a threshold of its own, which the scan and the flood must take row by
  // row (with the top row's everywhere, the lower rows' background would be bright). Six
  // discs of radius 6 at known centres.
  cv::Mat narrow(480, 64, CV_8UC1);
  for (int y = 0; y < narrow.rows; ++y)
    narrow.row(y).setTo(cv::Scalar(20.0 + 40.0 * y / narrow.rows));
  cv::Mat noise(narrow.size(), CV_8UC1);
  cv::randn(noise, 0, 2);  // |noise| below 0 clips, so the noise only brightens
  cv::add(narrow, noise, narrow);
  std::vector<Eigen::Vector2d> centres;
  for (int k = 0; k < 6; ++k) {
    centres.emplace_back(20.25 + 4.125 * k, 40.5 + 75.25 * k);
    cv::circle(narrow,
               cv::Point(static_cast<int>(centres.back().x() * 16),
                         static_cast<int>(centres.back().y() * 16)),
               6 * 16, cv::Scalar(230), cv::FILLED, cv::LINE_AA, 4);
  }
  std::vector<Detection> found;
  da.Detect(narrow, &found);
  ASSERT_EQ(found.size(), centres.size());
  for (const Eigen::Vector2d& c : centres) {
    double best = 1e9;
    for (const Detection& d : found) best = std::min(best, (d.uv_px - c).norm());
    EXPECT_LT(best, 0.2) << c.transpose();
  }
}

TEST(BlobDetector, NoAllocationPerFrameAfterWarmUp) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  BlobDetector det(StandardBlobOptions());
  std::vector<Detection> d;
  d.reserve(64);
  for (int i = 0; i < 20; ++i) det.Detect(frames[i].image, &d);  // warm-up
  const int64_t before = g_allocations.load();
  for (int i = 20; i < 120; ++i) det.Detect(frames[i].image, &d);
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(RowMoments, VectorPathEqualsTheScalarLoop) {
  // Every length 0..80 at offsets around zero and near the +-180 limit, with the
  // masked last step (enough readable bytes) and the scalar tail (not enough).
  std::mt19937 rng(7);
  std::vector<uint8_t> row(300);
  for (uint8_t& v : row) v = static_cast<uint8_t>(rng() & 255);
  for (int n = 0; n <= 80; ++n) {
    for (int a : {-40, -7, 0, 3, -180, 180 - n}) {
      for (int readable : {n, n + 16}) {
        const RowMomentSums ref = RowMomentsScalar(row.data() + 5, n, a);
        const RowMomentSums got = RowMoments(row.data() + 5, n, a, readable);
        ASSERT_EQ(got.s0, ref.s0) << n << " " << a;
        ASSERT_EQ(got.s1, ref.s1) << n << " " << a;
        ASSERT_EQ(got.s2, ref.s2) << n << " " << a;
        ASSERT_EQ(RowSum(row.data() + 5, n, readable), ref.s0) << n;
      }
    }
  }
  // The largest sums the vector path takes: every pixel 255 over the whole range
  // -180 <= x <= 180, and over its positive half (the int32 lanes' bound).
  const std::vector<uint8_t> white(400, 255);
  for (auto [n, a] : {std::pair{361, -180}, std::pair{181, 0}, std::pair{181, -180}}) {
    const RowMomentSums ref = RowMomentsScalar(white.data(), n, a);
    const RowMomentSums got = RowMoments(white.data(), n, a, 400);
    EXPECT_EQ(got.s0, ref.s0) << n << " " << a;
    EXPECT_EQ(got.s1, ref.s1) << n << " " << a;
    EXPECT_EQ(got.s2, ref.s2) << n << " " << a;
  }
}

TEST(BlobDetector, CoarseRowScanFindsExactlyWhatTheFullScanFinds) {
  // The coarse scan reads every scan_row_step-th row and floods the blobs from there;
  // the runs and components must be the full scan's exactly, and so the detections (up
  // to the noise estimate, sampled on the scanned rows, which decides whether the
  // local background gets a slope: a few thousandths of a pixel): on
  // widths that are not a multiple of the 64-pixel block, wider than 64 blocks, with
  // discs on the borders, at the smallest accepted radius and touching pairs.
  std::mt19937 rng(11);
  for (int width : {100, 650, 1000, 4200}) {
    cv::Mat img(240, width, CV_8UC1);
    cv::randn(img, 30, 2);
    std::uniform_real_distribution<double> ux(0, width - 1), uy(0, 239), ur(3.0, 14.0);
    for (int k = 0; k < 25; ++k) {
      const Eigen::Vector2d at = DrawVectors2(ux, uy, rng);
      const cv::Point2d c(at.x(), at.y());
      cv::circle(img, cv::Point(static_cast<int>(c.x * 16), static_cast<int>(c.y * 16)),
                 static_cast<int>(ur(rng) * 16), cv::Scalar(200), cv::FILLED, cv::LINE_AA, 4);
    }
    cv::circle(img, cv::Point(width - 2, 120), 6, cv::Scalar(220), cv::FILLED,
               cv::LINE_AA);                                                         // right border
    cv::circle(img, cv::Point(40, 1), 8, cv::Scalar(220), cv::FILLED, cv::LINE_AA);  // top border
    cv::circle(img, cv::Point(60, 238), 5, cv::Scalar(220), cv::FILLED, cv::LINE_AA);  // bottom
    cv::circle(img, cv::Point(63, 60), 3, cv::Scalar(220), cv::FILLED,
               cv::LINE_AA);  // across a block edge
    // Across the edge of the first 64 blocks, where a row's block bits go on in a second
    // word: a disc, and two hooks, a line of ten pixels touching a stub of two only
    // diagonally across that edge; the stubs' rows are scanned neither at step 4 nor at
    // step 6, so only the flood across the edge finds them.
    if (width > 64 * 64 + 20) {
      const int edge = 64 * 64;
      cv::circle(img, cv::Point(edge, 150), 9, cv::Scalar(220), cv::FILLED, cv::LINE_AA);
      img(cv::Rect(edge - 1, 190, 1, 10)).setTo(220);  // the line left of the edge ...
      img(cv::Rect(edge, 200, 1, 2)).setTo(220);       // ... and its stub right of it
      img(cv::Rect(edge, 214, 1, 10)).setTo(220);
      img(cv::Rect(edge - 1, 224, 1, 2)).setTo(220);
    }
    for (double min_radius : {3.0, 4.0}) {
      BlobDetectorOptions full;
      // A fixed threshold: the automatic one samples the scanned rows, so it would
      // differ by a fraction of a grey level between the two scans.
      full.threshold_mode = ThresholdMode::kFixed;
      full.fixed_threshold = 60;
      full.min_radius_px = min_radius;
      full.scan_row_step = 1;
      BlobDetectorOptions coarse = full;
      coarse.scan_row_step = 0;  // floor(2 r_min - 2): 4 and 6 rows
      BlobDetector df(full), dc(coarse);
      std::vector<Detection> a, b;
      df.Detect(img, &a);
      dc.Detect(img, &b);
      ASSERT_GT(a.size(), 5u) << width;
      ASSERT_EQ(a.size(), b.size()) << "width " << width << " r_min " << min_radius;
      for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_LT((a[i].uv_px - b[i].uv_px).norm(), 0.03) << width << " " << i;
        EXPECT_NEAR(a[i].radius_px, b[i].radius_px, 0.01);
        EXPECT_EQ(a[i].clipped, b[i].clipped);
        EXPECT_EQ(a[i].merged, b[i].merged);
      }
      // Every row read: the components are the 8-connected ones of all pixels above the
      // threshold, as OpenCV labels them.
      cv::Mat labels;
      EXPECT_EQ(df.last_stats().num_components,
                cv::connectedComponents(img > full.fixed_threshold, labels, 8) - 1)
          << width;
      EXPECT_EQ(df.last_stats().num_runs, dc.last_stats().num_runs);
      EXPECT_EQ(df.last_stats().num_components, dc.last_stats().num_components);
      EXPECT_EQ(df.last_stats().num_rejected, dc.last_stats().num_rejected);
      // The scan takes two blocks a compare where the rows are 16-byte aligned and one
      // elsewhere: the frame with rows padded to a multiple of 64 bytes and the frame one
      // byte off that alignment give the same detections, to the bit.
      const int padded = (width + 63) / 64 * 64;
      cv::Mat store_aligned(img.rows, padded, CV_8UC1), store_odd(img.rows, padded + 16, CV_8UC1);
      cv::Mat aligned = store_aligned(cv::Rect(0, 0, width, img.rows));
      cv::Mat odd = store_odd(cv::Rect(1, 0, width, img.rows));
      img.copyTo(aligned);
      img.copyTo(odd);
      ASSERT_EQ(reinterpret_cast<uintptr_t>(aligned.data) % 16, 0u);
      ASSERT_NE(reinterpret_cast<uintptr_t>(odd.data) % 16, 0u);
      std::vector<Detection> c, d;
      dc.Detect(aligned, &c);
      dc.Detect(odd, &d);
      ASSERT_EQ(c.size(), b.size()) << width;
      ASSERT_EQ(d.size(), b.size()) << width;
      for (size_t i = 0; i < b.size(); ++i) {
        EXPECT_EQ(c[i].uv_px, b[i].uv_px) << width << " " << i;
        EXPECT_EQ(d[i].uv_px, b[i].uv_px) << width << " " << i;
        EXPECT_EQ(c[i].radius_px, b[i].radius_px);
        EXPECT_EQ(d[i].radius_px, b[i].radius_px);
      }
    }
  }
}

TEST(BlobDetector, GivesUpOnAFrameOfTooManyRunsAndIsCleanForTheNext) {
  // A frame with more runs than max_runs (a light into the lens, a striped glare) yields
  // no detections and `gave_up`; the flood's buffers must then be as clean as after any
  // frame: the next ordinary frame gives what a new detector gives, bit for bit.
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  // Vertical stripes 2 px wide over the left half, every row: 5 blocks of 64 px and 80
  // runs a row, 480 rows. max_runs 2000 stops the flood (2,400 blocks); 3000 lets it
  // finish and stops the run extraction instead (38,400 runs).
  cv::Mat glare(frames[0].image.size(), CV_8UC1, cv::Scalar(30));
  for (int x = 0; x < glare.cols / 2; x += 4) glare.colRange(x, x + 2).setTo(230);
  for (int max_runs : {2000, 3000}) {
    BlobDetectorOptions o = StandardBlobOptions();
    o.threshold_mode = ThresholdMode::kFixed;
    o.max_runs = max_runs;
    BlobDetector used(o);
    std::vector<Detection> d;
    used.Detect(glare, &d);
    EXPECT_TRUE(used.last_stats().gave_up) << max_runs;
    EXPECT_TRUE(d.empty());
    for (int i = 0; i < 5; ++i) {
      BlobDetector fresh(o);
      std::vector<Detection> expected;
      fresh.Detect(frames[i].image, &expected);
      used.Detect(frames[i].image, &d);
      EXPECT_FALSE(used.last_stats().gave_up);
      ASSERT_EQ(d.size(), expected.size()) << "max_runs " << max_runs << " frame " << i;
      ASSERT_FALSE(d.empty());
      for (size_t k = 0; k < d.size(); ++k) {
        EXPECT_EQ(d[k].uv_px, expected[k].uv_px) << "frame " << i;
        EXPECT_EQ(d[k].radius_px, expected[k].radius_px);
      }
      EXPECT_EQ(used.last_stats().num_runs, fresh.last_stats().num_runs);
      used.Detect(glare, &d);  // and again between the frames
      EXPECT_TRUE(used.last_stats().gave_up);
    }
  }
}

TEST(FrameSetDetector, ParallelCamerasGiveTheSequentialResult) {
  Camera cam;
  const auto& frames = StandardFrames(&cam);
  FrameSetDetector fsd(4, DetectMethod::kFast, StandardBlobOptions(), {}, 4);
  EXPECT_EQ(fsd.num_threads(), 4);
  std::vector<BlobDetector> seq(4, BlobDetector(StandardBlobOptions()));
  std::vector<std::vector<Detection>> par;
  std::vector<Detection> one;
  for (int set = 0; set < 20; ++set) {
    std::vector<cv::Mat> images;
    for (int k = 0; k < 4; ++k) images.push_back(frames[set * 4 + k].image);
    images[3] = (set % 5 == 0) ? cv::Mat() : images[3];  // a camera without an image
    fsd.DetectFrameSet(images, &par);
    ASSERT_EQ(par.size(), 4u);
    for (int k = 0; k < 4; ++k) {
      if (images[k].empty()) {
        EXPECT_TRUE(par[k].empty());
        continue;
      }
      seq[k].Detect(images[k], &one);
      ASSERT_EQ(par[k].size(), one.size());
      for (size_t i = 0; i < one.size(); ++i) EXPECT_EQ(par[k][i].uv_px, one[i].uv_px);
    }
  }
  // A bad image in one camera is a CheckError raised in the caller.
  std::vector<cv::Mat> bad(4, frames[0].image);
  bad[2] = cv::Mat(10, 10, CV_32F, cv::Scalar(0));
  EXPECT_THROW(fsd.DetectFrameSet(bad, &par), CheckError);
}

TEST(EllipseFit, RecoversAnEllipseAndACircle) {
  std::vector<Eigen::Vector2d> pts;
  for (int k = 0; k < 40; ++k) {
    const double t = 2 * M_PI * k / 40;
    const Eigen::Vector2d p(8 * std::cos(t), 5 * std::sin(t));
    const double a = 0.3;
    pts.emplace_back(100 + std::cos(a) * p.x() - std::sin(a) * p.y(),
                     50 + std::sin(a) * p.x() + std::cos(a) * p.y());
  }
  const auto e = FitEllipse(pts);
  ASSERT_TRUE(e.has_value());
  EXPECT_NEAR(e->center.x(), 100, 1e-9);
  EXPECT_NEAR(e->center.y(), 50, 1e-9);
  EXPECT_NEAR(e->semi_major, 8, 1e-9);
  EXPECT_NEAR(e->semi_minor, 5, 1e-9);
  std::vector<Eigen::Vector2d> arc;
  for (int k = 0; k < 20; ++k) {
    const double t = M_PI * k / 20;  // half a circle only
    arc.emplace_back(3 + 7 * std::cos(t), -2 + 7 * std::sin(t));
  }
  const auto c = FitCircle(arc);
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->center.x(), 3, 1e-9);
  EXPECT_NEAR(c->center.y(), -2, 1e-9);
  EXPECT_NEAR(c->radius, 7, 1e-9);
}

}  // namespace
}  // namespace ocelli
namespace ocelli {
namespace {

// The default 16 boundary samples give the silhouette that 256 give (the trapezoidal rule
// on a smooth periodic integrand), so the correction is exact with them: checked on a
// strongly distorted lens (k1 = -0.35, k2 = 0.15) at the centre and near the corners, for
// spheres imaged 10 to 40 px in radius.
TEST(SphereCenter, SixteenBoundarySamplesAreExactOnAStronglyDistortedLens) {
  SyntheticFramesOptions o;
  Camera cam = SyntheticCamera(o);
  cam.params[4] = -0.35;
  cam.params[5] = 0.15;
  SphereCenterOptions fine;
  fine.boundary_samples = 256;
  ASSERT_EQ(SphereCenterOptions().boundary_samples, 16);
  for (double D : {1200.0, 600.0, 300.0}) {
    for (const Eigen::Vector2d& at :
         {Eigen::Vector2d(15, 15), Eigen::Vector2d(320, 240), Eigen::Vector2d(600, 400)}) {
      const Eigen::Vector2d xy = cam.CamFromImg(at);
      const Eigen::Vector3d c = D * Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
      const auto sil = ProjectSphereSilhouette(cam, c, 10, fine);
      ASSERT_TRUE(sil.has_value());
      const auto r = CorrectSphereCenter(cam, 10, sil->centroid_px, sil->radius_px);
      ASSERT_TRUE(r.ok()) << r.status().message();
      EXPECT_LT((r->uv_px - cam.ImgFromCam(c)).norm(), 1e-9)
          << "at " << at.transpose() << ", distance " << D;
    }
  }
}

// The tabulated correction against the exact solve, blob by blob: true silhouettes of
// spheres at random places and distances (radii 1.5-40 px) on the papers' lens and on a
// strongly distorted one. The table must agree far below any detector's noise (0.009 px
// on these frames): within 1e-4 px everywhere, and the correction it applies must be
// the real one (it moves centres by up to 0.28 px on the papers' lens, 0.04 px on the other).
TEST(SphereCenterTable, AgreesWithTheExactSolveOverTheImage) {
  SyntheticFramesOptions o;
  Camera papers = SyntheticCamera(o);
  Camera strong = papers;
  strong.params[4] = -0.35;
  strong.params[5] = 0.15;
  for (const Camera* cam : {&papers, &strong}) {
    SphereCenterTable table(*cam);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> uu(3, cam->width - 4), vv(3, cam->height - 4);
    std::uniform_real_distribution<double> log_r(std::log(1.5), std::log(40.0));
    double worst = 0, largest_correction = 0;
    int n = 0;
    for (int k = 0; k < 3000; ++k) {
      const Eigen::Vector2d at = DrawVectors2(uu, vv, rng);
      const double r_px = std::exp(log_r(rng));
      const Result<SphereCenterResult> exact = CorrectSphereCenter(*cam, 10, at, r_px);
      if (!exact.ok()) continue;
      const Result<Eigen::Vector2d> fast = table.Correct(at, r_px);
      ASSERT_TRUE(fast.ok()) << fast.status().message();
      worst = std::max(worst, (*fast - exact->uv_px).norm());
      largest_correction = std::max(largest_correction, (exact->uv_px - at).norm());
      ++n;
    }
    std::printf(
        "%s lens: %d blobs, table vs exact worst %.2e px (corrections up to %.3f px), "
        "%d nodes solved\n",
        cam == &papers ? "papers'" : "strong", n, worst, largest_correction, table.nodes_solved());
    EXPECT_GE(n, 2900);
    EXPECT_GT(largest_correction, 0.03);
    EXPECT_LT(worst, 1e-4);
  }
}

}  // namespace
}  // namespace ocelli
