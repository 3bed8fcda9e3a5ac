// Synthetic rigs and 2-D observations with known truth, for the recon tests and the
// reconstruction benchmark: project known 3-D points through a known rig, add Gaussian
// pixel noise, keep 2-D track ids consistent over frames (one 2-D track per marker and
// camera), shuffle the observation order per camera.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/track/observation.h"

namespace ocelli {

struct SyntheticRigOptions {
  int num_cameras = 4;
  int width = 640;
  int height = 480;
  double focal_px = 1190.0;     // the papers' 4-camera rig at 1.2 m
  double distance_mm = 1200.0;  // from the cameras to the origin, which all look at
  // Cameras on a ring around the z axis, alternately this high above and below
  // the z = 0 plane (mm), so no two cameras share an epipolar plane with the origin.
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

}  // namespace ocelli
