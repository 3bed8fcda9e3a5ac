// Synthetic data with known truth, for the tests and the benchmarks of every layer:
//  - rigs (a ring of cameras looking at the origin, or random cameras and models) and
//    2-D observations: known 3-D points projected through a known rig with Gaussian
//    pixel noise, 2-D track ids consistent over frames (one 2-D track per marker and
//    camera), the observation order shuffled per camera;
//  - rendered frames: spheres placed at random (seeded) in front of one camera,
//    rendered by the simulator (render.h), with the projected centre and the silhouette
//    of each (camera/sphere_image.h) as truth.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <random>
#include <span>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/camera/sphere_image.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/sim/render.h"

namespace ocelli {

struct SyntheticRigOptions {
  int num_cameras = 4;
  int width = 640;
  int height = 480;
  double focal_px = 1190.0;     // the papers' 4-camera rig at 1.2 m
  double distance_mm = 1200.0;  // from the cameras to the origin, which all look at
  // Cameras on a ring around the z axis, alternately this high above the z = 0 plane
  // and 0.6 times this below it (mm), so no two cameras share an epipolar plane with the
  // origin.
  double height_mm = 500.0;
  // Radial distortion k1 of an OpenCV-model camera (0: pinhole model).
  double k1 = 0.0;
};

// Cameras on a ring looking at the origin; camera ids 0..n-1.
Rig MakeRingRig(const SyntheticRigOptions& options);

// n cameras at random directions (elevation -30..60 deg), random distances in
// [0.8, 1.5] x distance_mm, looking at random points within 100 mm of the origin, with a
// random roll; random model among pinhole, opencv (k1 in [-0.3, 0.1]) and
// zhang_inverse. For the Cramer-Rao test.
Rig MakeRandomRig(int num_cameras, const SyntheticRigOptions& options, std::mt19937_64* rng);

struct SyntheticObservationOptions {
  double noise_px = 0.2;  // Gaussian, per coordinate
  bool shuffle = true;    // randomise the order of observations within a camera
  // Points outside the image (or behind the camera) are not observed.
  bool clip_to_image = true;
  // False detections per camera, uniform over the image, each with a 2-D track id of
  // its own (>= 1'000'000'000, new every frame set): reflections, noise blobs.
  int clutter_per_camera = 0;
};

// One frame set: marker k at points[k] seen by every camera that sees it (and is not
// listed in hidden[k] as a camera index, when hidden is not empty), with 2-D track id
// track_ids[k] (the same in every camera; give consistent ids over frames). The
// observations' marker_id stays invalid (the tracker fills it).
FrameSet MakeSyntheticFrameSet(const Rig& rig, std::span<const Eigen::Vector3d> points,
                               std::span<const int64_t> track_ids, int64_t sequence, double time_s,
                               const SyntheticObservationOptions& options, std::mt19937_64* rng,
                               const std::vector<std::vector<int>>& hidden = {});

// ---- Rendered frames of one camera ----
struct SyntheticFramesOptions {
  // The papers' camera: 640x480, f = 1190 px (8 mm lens, 6.7 um pixels).
  int width = 640;
  int height = 480;
  double focal_px = 1190;
  // Mild Brown-Conrady distortion (k1, k2, p1, p2) when true, pinhole otherwise.
  bool distortion = true;
  int spheres_per_frame = 3;
  double sphere_radius_mm = 10;  // 20 mm diameter, as in the papers
  // Image radius range (the sphere's distance is chosen to give it).
  double min_radius_px = 4;
  double max_radius_px = 25;
  // Gap kept between silhouettes (pixels) and between a silhouette and the border.
  double min_gap_px = 4;
  double border_gap_px = 3;
  RenderOptions render;  // noise_sigma is set from noise_sigma below
  double noise_sigma = 2;
  uint64_t seed = 1;
};

struct SyntheticSphere {
  Eigen::Vector3d center_in_cam = Eigen::Vector3d::Zero();
  Eigen::Vector2d projected_center_px = Eigen::Vector2d::Zero();  // image of the centre
  SphereSilhouette silhouette;                                    // what a blob measures
};

struct SyntheticFrame {
  cv::Mat image;  // CV_8UC1
  std::vector<SyntheticSphere> spheres;
};

Camera SyntheticCamera(const SyntheticFramesOptions& options);

// n frames from `camera`, spheres placed uniformly over the image (fully visible,
// not touching) with image radii uniform in [min_radius_px, max_radius_px].
std::vector<SyntheticFrame> RenderSyntheticFrames(const Camera& camera,
                                                  const SyntheticFramesOptions& options, int n);

// One frame with the given spheres (camera coordinates, mm), for hand-made scenes.
SyntheticFrame RenderSyntheticFrame(const Camera& camera,
                                    const std::vector<Eigen::Vector3d>& centers_in_cam,
                                    double radius_mm, const RenderOptions& render,
                                    std::mt19937_64* rng);

}  // namespace ocelli
