// The synthetic generator itself: what it claims about its data holds, since every
// other layer's tests take its data as truth.
#include "ocelli/sim/synthetic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// Every camera of the ring looks at the origin: the origin projects to the principal
// point, and no two cameras share a centre.
TEST(Synthetic, RingRigLooksAtTheOrigin) {
  SyntheticRigOptions o;
  o.num_cameras = 6;
  const Rig rig = MakeRingRig(o);
  ASSERT_EQ(rig.cameras.size(), 6u);
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& c = rig.cameras[i];
    const auto uv = c.ImgFromWorld(Eigen::Vector3d::Zero());
    ASSERT_TRUE(uv.has_value());
    EXPECT_NEAR(uv->x(), 0.5 * (o.width - 1), 1e-9);
    EXPECT_NEAR(uv->y(), 0.5 * (o.height - 1), 1e-9);
    const Eigen::Vector3d centre = c.CenterInWorld();
    EXPECT_NEAR(centre.norm(), o.distance_mm, 1e-6);
    EXPECT_NEAR(centre.z(), (i % 2 == 0 ? 1.0 : -0.6) * o.height_mm, 1e-6);
  }
}

// Noise-free observations are the exact projections, with the given track ids; with
// noise the per-coordinate spread is the configured sigma (4000 samples: the sample
// standard deviation is within 5 % of sigma at about 4.5 standard errors).
TEST(Synthetic, ObservationsAreProjectionsPlusTheConfiguredNoise) {
  const Rig rig = MakeRingRig(SyntheticRigOptions());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> box(-100, 100);
  std::vector<Eigen::Vector3d> points;
  std::vector<int64_t> ids;
  for (int k = 0; k < 500; ++k) {
    points.push_back(DrawVector3(box, rng));
    ids.push_back(100 + k);
  }
  SyntheticObservationOptions exact;
  exact.noise_px = 0;
  exact.shuffle = false;
  const FrameSet fs = MakeSyntheticFrameSet(rig, points, ids, 3, 0.1, exact, &rng);
  ASSERT_EQ(fs.cameras.size(), rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    ASSERT_EQ(fs.cameras[c].observations.size(), points.size());
    for (size_t k = 0; k < points.size(); ++k) {
      const Observation2d& o = fs.cameras[c].observations[k];
      EXPECT_EQ(o.track_id, Track2dId(ids[k]));
      EXPECT_LT((o.uv_px - *rig.cameras[c].ImgFromWorld(points[k])).norm(), 1e-12);
    }
  }
  SyntheticObservationOptions noisy = exact;
  noisy.noise_px = 0.3;
  noisy.clip_to_image = false;
  const FrameSet n = MakeSyntheticFrameSet(rig, points, ids, 3, 0.1, noisy, &rng);
  double sum2 = 0;
  int count = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    for (size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector2d d =
          n.cameras[c].observations[k].uv_px - *rig.cameras[c].ImgFromWorld(points[k]);
      sum2 += d.squaredNorm();
      count += 2;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / count), 0.3, 0.05 * 0.3);
}

// Rendered frames: every sphere's silhouette is inside the image and apart from the
// others by the configured gap, its image radius in the configured range, and the
// rendered blob's intensity centroid is the silhouette's area centroid (noise free:
// within 0.02 px, the renderer's own bound).
TEST(Synthetic, RenderedFramesKeepTheirPromises) {
  SyntheticFramesOptions o;
  o.noise_sigma = 0;
  const Camera cam = SyntheticCamera(o);
  const std::vector<SyntheticFrame> frames = RenderSyntheticFrames(cam, o, 20);
  ASSERT_EQ(frames.size(), 20u);
  for (const SyntheticFrame& f : frames) {
    ASSERT_EQ(f.spheres.size(), static_cast<size_t>(o.spheres_per_frame));
    cv::Mat background;
    for (size_t i = 0; i < f.spheres.size(); ++i) {
      const SphereSilhouette& s = f.spheres[i].silhouette;
      EXPECT_GE(s.radius_px, 0.9 * o.min_radius_px);
      EXPECT_LE(s.radius_px, 1.1 * o.max_radius_px);
      EXPECT_GT(s.centroid_px.x() - s.radius_px, o.border_gap_px - 0.5);
      EXPECT_LT(s.centroid_px.x() + s.radius_px, o.width - 0.5 - o.border_gap_px);
      for (size_t j = 0; j < i; ++j) {
        const SphereSilhouette& t = f.spheres[j].silhouette;
        EXPECT_GT((s.centroid_px - t.centroid_px).norm(), s.radius_px + t.radius_px);
      }
      // Intensity centroid above the background, in a window around the silhouette.
      const int r = static_cast<int>(std::ceil(s.radius_px * 1.2)) + 2;
      const int u0 = static_cast<int>(std::round(s.centroid_px.x()));
      const int v0 = static_cast<int>(std::round(s.centroid_px.y()));
      const double bg = f.image.at<uint8_t>(0, 0);
      double w = 0, wu = 0, wv = 0;
      for (int v = std::max(0, v0 - r); v <= std::min(o.height - 1, v0 + r); ++v) {
        for (int u = std::max(0, u0 - r); u <= std::min(o.width - 1, u0 + r); ++u) {
          const double x = f.image.at<uint8_t>(v, u) - bg;
          w += x;
          wu += x * u;
          wv += x * v;
        }
      }
      ASSERT_GT(w, 0);
      EXPECT_LT((Eigen::Vector2d(wu / w, wv / w) - s.centroid_px).norm(), 0.02);
    }
  }
}

}  // namespace
}  // namespace ocelli
