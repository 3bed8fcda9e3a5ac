// Wand calibration: every camera's pose from a wand of 2 or 3 markers at known distances
// waved through the volume, as Motive, Vicon and Low-Cost-Mocap calibrate a room. The
// cameras' intrinsics are known (each camera's board calibration or rig entry) and held
// fixed; nothing about their poses is.
//
// Steps:
//   1. per camera and frame, the blobs are taken for the wand if there are as many as
//      the wand has markers and they lie far enough apart (3 markers: on one line in the
//      undistorted image, ordered by the collinear distance ratio: the middle marker lies
//      between the other two, the end nearer to it is marker 0; the wand's markers are at
//      0 < offsets[1] < offsets[2] along its axis, offsets[1] away from offsets[2] / 2 so
//      the two ends differ). A 2-marker wand's ends look alike: which blob is which end
//      is left open here and decided across cameras (steps 2 and 3);
//   2. for every pair of cameras that saw the wand in the same frames, the essential
//      matrix of the normalised correspondences (OpenCV, RANSAC) gives their relative
//      pose up to scale, the scale from the triangulated wand's length (median). With 2
//      markers each frame pairs the ends one way or the other: a RANSAC of its own draws
//      4 frames, tries the 16 pairings of their ends (8-point essential matrix each) and
//      scores every frame by the pairing of smaller Sampson error; the pairing of the
//      best hypothesis is kept for the frames it explains and the rest left out;
//   3. the poses are chained over the maximum spanning tree of the pairs (weight: inlier
//      frames), rooted at the camera with the most shared frames: the root's camera
//      frame is the world until `ocelli calibrate world` sets the floor. With 2 markers
//      the ends are then labelled in every frame for all its cameras at once: from each
//      camera in turn as the reference, every other camera takes the pairing of smaller
//      Sampson error against the cameras labelled so far (the reference that labels the
//      most cameras wins); a camera whose pairing is not clearly the better one, or
//      explains nothing, is left out of the frame;
//   4. one bundle adjustment (Ceres, Levenberg-Marquardt) over every camera's pose (the
//      root's held, the gauge) and every frame's wand (marker 0's position and the unit
//      axis: the wand's length and straightness hold exactly, which fixes the scale),
//      minimising the reprojection error in pixels with a Huber loss; then the
//      observations whose residual exceeds gate_sigmas times the noise (estimated from
//      the residuals, robustly) are dropped and the adjustment is run again. With 2
//      markers each observation first takes the pairing of its ends that fits the
//      adjusted wand better, so a labelling from the rough poses of step 3 is corrected.
// The quality report (WandQuality): reprojection RMS per camera, the wand's length
// measured by free triangulation (each marker on its own, no wand constraint) against
// its known length over every frame (mean, sd, worst), and per camera a coarse grid of
// where in the image the wand was seen; DrawWandCoverage (wand_coverage_plot.h) draws
// where in the volume.
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/util/status.h"

namespace ocelli {

// The blobs one camera saw in one frame (unordered, pixels of the image as captured).
struct WandObservation {
  int frame = 0;
  int camera = 0;  // index into the rig given to CalibrateWand
  std::vector<Eigen::Vector2d> blobs_px;
};

struct WandCalibrationOptions {
  // The markers' positions along the wand's axis, mm, from marker 0: {0, L} (2 markers,
  // L the wand's length) or {0, a, b} with 0 < a < b and a not within 10% of b / 2 (the
  // ends must be told apart).
  std::vector<double> offsets_mm = {0, 165, 500};
  // Detection noise (px, per coordinate) expected; sets the Huber scale (2 sigma) and
  // the RANSAC threshold of the pairs.
  double noise_px = 0.2;
  // After the first adjustment, observations with a marker residual above this many
  // estimated sigmas are dropped.
  double gate_sigmas = 5;
  // The 3 blobs are a wand if the middle one lies this close to the line through the
  // ends (px).
  double collinear_tol_px = 3;
  // ... and the wand is at least this long in the image (px).
  double min_length_px = 30;
  // A pair of cameras is used for the initial poses if it shared this many frames.
  int min_pair_frames = 8;
  // The image grid of the coverage map (cells across x down).
  int coverage_cols = 8, coverage_rows = 6;
  int max_iterations = 100;

  std::string Validate() const;
};

// "" or what is wrong with a wand's marker positions (WandCalibrationOptions::offsets_mm).
std::string ValidateWandOffsets(const std::vector<double>& offsets_mm);

struct WandCameraQuality {
  int observations = 0;  // frames whose wand this camera contributes
  int rejected = 0;      // dropped by the collinearity test or the residual gate
  double rms_px = 0;     // reprojection RMS over its markers
  // coverage_rows x coverage_cols counts of wand markers seen per image cell (row major).
  std::vector<int> coverage;
  double coverage_fraction = 0;  // cells with at least one marker
};

struct WandQuality {
  std::vector<WandCameraQuality> cameras;  // rig order
  double rms_px = 0;
  int frames = 0;   // frames with the wand seen by >= 2 cameras after the gate
  int markers = 0;  // the wand's
  // Wand length (marker 0 to the last) by free triangulation minus its known length.
  double length_error_mean_mm = 0, length_error_sd_mm = 0, length_error_rms_mm = 0;
  double length_error_worst_mm = 0;
  // The volume the wand's centre swept (in the result's world frame), mm.
  Eigen::Vector3d volume_min_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d volume_max_mm = Eigen::Vector3d::Zero();
  int coverage_cols = 0, coverage_rows = 0;
};

struct WandCalibrationResult {
  Rig rig;  // input intrinsics, cam_from_world in the root camera's frame (mm)
  int root_camera = 0;
  std::vector<std::pair<int, int>> tree;  // (parent, child) edges of the spanning tree
  // Per frame used: the wand's markers in the world (offsets_mm's order), mm, and how
  // many cameras' observations of it were kept.
  std::map<int, std::vector<Eigen::Vector3d>> markers_in_world;
  std::map<int, int> cameras_in_frame;
  WandQuality quality;
};

// `rig` gives each camera's intrinsics and size (its cam_from_world is ignored).
// Errors (Degenerate): a camera that never saw the wand with another camera, pairs too
// few to connect every camera, a failed adjustment.
Result<WandCalibrationResult> CalibrateWand(const Rig& rig,
                                            const std::vector<WandObservation>& observations,
                                            const WandCalibrationOptions& options = {});

// Orders 3 blobs as the wand's markers 0, 1, 2 (step 1), in the undistorted normalised
// image of `camera`; false if they do not look like the wand (or it has 2 markers).
bool OrderWandBlobs(const Camera& camera, const WandCalibrationOptions& options,
                    const std::vector<Eigen::Vector2d>& blobs_px,
                    std::array<Eigen::Vector2d, 3>* ordered_px);

// {"method": "wand", "wand_markers", "root_camera", "rms_px", "frames",
// "wand_length_error_mean_mm",
//  "..._sd_mm", "..._rms_mm", "..._worst_mm", "volume_min_mm", "volume_max_mm",
//  "cameras": [{"id", "observations", "rejected", "rms_px", "coverage_fraction",
//  "center_mm", "coverage": [[row of counts], ...]}]}
nlohmann::json WandCalibrationJson(const WandCalibrationResult& result);
// The readable report: a line per camera, the wand length, and each camera's coverage
// map (one character per cell: ' ' none, '.' < 5, 'o' < 20, '#' more).
std::string WandCalibrationReport(const WandCalibrationResult& result);

}  // namespace ocelli
