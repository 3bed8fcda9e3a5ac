// Rendered test frames with known truth, shared by the detector tests and the
// benchmark: spheres placed at random (seeded) in front of one camera, rendered by the
// simulator (sim/render.h), with the projected centre and the silhouette of each.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/detect/sphere_center.h"
#include "ocelli/sim/render.h"

namespace ocelli {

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
