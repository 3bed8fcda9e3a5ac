// The simulator's renderer: spheres (and dark occluders, and the calibration board)
// ray-traced through a camera model, distortion included, into 8-bit grey images.
//
// How a pixel is made: every pixel (u, v) is split into S x S supersamples (S =
// RenderOptions::supersamples_per_axis); each supersample's pixel position is mapped
// through the camera model to a ray (Camera::CamFromImg), the ray is intersected with
// every primitive whose image bounding box contains the pixel, the nearest hit wins and
// is shaded, a miss takes the background; the pixel is the mean of its supersamples,
// plus Gaussian noise, rounded and saturated to [0, 255].
//
// Cost: the rays are read from a per-camera table of undistorted normalised
// coordinates at the pixel corners (built once per camera, cached), bilinearly
// interpolated inside the pixel. For pinhole and every linear map this is exact; for the
// mild distortions of the simulated rigs the interpolation error is below 1e-5 px. Only
// pixels inside a primitive's image bounding box (the projected silhouette with a
// safety margin) are traced, so a frame costs about the spheres' area, not the image's.
//
// Conventions: world in mm, pixels of the captured (distorted) image with the origin at
// the centre of the top-left pixel (so the image spans [-0.5, W - 0.5] x [-0.5, H - 0.5]).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/geometry/rigid3.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/util/ids.h"

namespace ocelli {

// One sphere of the scene at the frame's time (the middle of the exposure).
struct SphereInstance {
  MarkerId marker;
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();
  double radius_mm = 10.0;
  // Used only for motion blur: the centre moves linearly over the exposure.
  Eigen::Vector3d velocity_mm_per_s = Eigen::Vector3d::Zero();
};

// An opaque, dark object that blocks rays (a hand, a tool, a post): used to hide markers
// from some cameras. Rendered with RenderOptions::occluder_grey.
struct Occluder {
  enum class Shape { kSphere, kBox };
  Shape shape = Shape::kSphere;
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();
  double radius_mm = 50.0;                                             // kSphere
  Eigen::Vector3d half_extents_mm = Eigen::Vector3d(50, 50, 50);       // kBox, in its own axes
  Eigen::Quaterniond world_from_box = Eigen::Quaterniond::Identity();  // kBox orientation
};

enum class Appearance {
  kRetroReflective,  // a flat bright disc with slight limb darkening (ring-light markers)
  kLitBall,          // a matte ball lit by one distant light (Lambertian) plus ambient
};

struct RenderOptions {
  // Supersamples per pixel along each axis (S x S per pixel); >= 1; 4 keeps a
  // rendered sphere's centroid within 0.001 px of its analytic ellipse centre (render_test).
  int supersamples_per_axis = 4;
  Appearance appearance = Appearance::kRetroReflective;
  // Grey level of the empty background and of a sphere's brightest point.
  double background = 12;
  double foreground = 230;
  // Retro-reflective: the rim is this fraction darker than the centre, shade =
  // 1 - limb_darkening * (1 - cos(angle between normal and view ray)). 0 = flat disc.
  double limb_darkening = 0.15;
  // Lit ball: direction towards the light in camera coordinates (normalised on use) and
  // the ambient fraction, shade = ambient + (1 - ambient) * max(0, n . light).
  Eigen::Vector3d light_in_cam = Eigen::Vector3d(-0.4, -0.5, -1.0);
  double ambient = 0.2;
  // Grey level of occluders (dark, opaque).
  double occluder_grey = 4;
  // Standard deviation of additive Gaussian pixel noise, grey levels; 0 = none. Drawn
  // per pixel by inverse CDF from 65536 quantiles (tails cut at 4.17 sigma), then the
  // sum is rounded and saturated to [0, 255].
  double noise_sigma = 0;
  // Motion blur: > 0 integrates over [t - exposure/2, t + exposure/2] with each sphere's
  // velocity (so a blurred sphere's centroid stays at its frame-time position).
  double exposure_s = 0;
  // Time slices per exposure when blurring; 0 = automatic (about 2 per pixel of travel,
  // at most 64).
  int blur_time_samples = 0;

  // "" if usable, else what is wrong.
  std::string Validate() const;
};

// 8-bit grey image (CV_8UC1), cam.height x cam.width. `rng` may be null when
// opts.noise_sigma == 0; otherwise it seeds the noise (one draw), so the same rng state
// gives the same image.
cv::Mat RenderSpheres(const Camera& cam, const std::vector<SphereInstance>& spheres,
                      const RenderOptions& opts, std::mt19937_64* rng);
// The same with occluders.
cv::Mat RenderScene(const Camera& cam, const std::vector<SphereInstance>& spheres,
                    const std::vector<Occluder>& occluders, const RenderOptions& opts,
                    std::mt19937_64* rng);

// Noise-free, unquantised grey levels as CV_32FC1 (background .. foreground). With
// background = 0 and foreground = 1 (and limb_darkening = 0) this is the exact
// supersampled coverage, for exact tests of detectors.
cv::Mat RenderSpheresFloat(const Camera& cam, const std::vector<SphereInstance>& spheres,
                           const RenderOptions& opts);
cv::Mat RenderSceneFloat(const Camera& cam, const std::vector<SphereInstance>& spheres,
                         const std::vector<Occluder>& occluders, const RenderOptions& opts);

// The chessboard (chessboard.h) at world_from_board, by ray-plane intersection,
// supersampled; reflectance r in [0, 1] becomes grey 20 + 215 r, off the board the
// background. Noise as in RenderSpheres. 8-bit grey.
cv::Mat RenderBoard(const Camera& cam, const ChessboardSpec& board, const Rigid3d& world_from_board,
                    const RenderOptions& opts, std::mt19937_64* rng);
constexpr double kBoardBlackGrey = 20;
constexpr double kBoardWhiteGrey = 235;

// The projected centre of a sphere (the image of its 3-D centre, what detectors report
// and truth_2d.csv holds); nullopt if behind the camera.
std::optional<Eigen::Vector2d> ProjectedCenter(const Camera& cam,
                                               const Eigen::Vector3d& p_in_world);

struct SphereVisibility {
  bool in_front = false;      // the whole sphere is in front of the camera
  bool inside_image = false;  // its silhouette lies fully inside the image
  // Fraction of the silhouette's rays (sampled over the disc) that hit a nearer sphere or
  // occluder first, in [0, 1].
  double occluded_fraction = 0;
  // in_front && inside_image && occluded_fraction == 0: a clean, whole view.
  bool visible = false;
};
// Visibility of spheres[index] in `cam`, the other spheres and the occluders blocking.
SphereVisibility ComputeSphereVisibility(const Camera& cam,
                                         const std::vector<SphereInstance>& spheres, int index,
                                         const std::vector<Occluder>& occluders);

// Image bounding box (inclusive pixel indices, clipped to the image) of a sphere's
// silhouette with a safety margin; nullopt if it is entirely outside the image or behind.
// Exposed for detectors' tests and for the renderer's own use.
std::optional<cv::Rect> SphereImageBox(const Camera& cam, const Eigen::Vector3d& center_in_world,
                                       double radius_mm);

}  // namespace ocelli
