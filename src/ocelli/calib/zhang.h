// Zhang's planar calibration: Z. Zhang, "A flexible new technique for camera
// calibration", IEEE TPAMI 22(11), 2000 (MSR-TR-98-71).
//
// Steps (section numbers of the paper):
//   1. per view, the plane-to-image homography H (normalised DLT, Hartley 1997, then
//      maximum-likelihood refinement of the image distances, appendix A);
//   2. closed-form intrinsics from the constraints h1^T B h2 = 0, h1^T B h1 = h2^T B h2
//      on B = A^-T A^-1 (sec. 3.1, appendix B): alpha, beta, gamma (skew), u0, v0;
//      with `fix_skew` the extra constraint gamma = 0 (B12 = 0) is added;
//   3. extrinsics per view from A^-1 H, the rotation made orthonormal by SVD (sec. 3.1,
//      appendix C);
//   4. radial distortion k1, k2 by linear least squares given the rest (sec. 3.3, eq. 13);
//   5. Levenberg-Marquardt over everything (sec. 3.3, eq. 14) with Ceres, autodiff
//      through the camera model's ImgFromCam.
// Model (camera_models.h): `zhang`, distortion from ideal to real normalised coordinates
// as in the paper, or `zhang_inverse`, the papers' modified radial model (Uttamang &
// Sangveraphunsiri): the same polynomial from real to ideal, so that reconstruction
// (pixel to ray) needs no iteration. For zhang_inverse, step 4 solves the linear
// equations of that direction: u - u_d = (u_d - u0)(k1 r_d^2 + k2 r_d^4).
//
// The board is the plane z = 0 of the points' frame (units as given: mm, inches...).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/calib/calibration_result.h"
#include "ocelli/calib/correspondences.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct ZhangOptions {
  // kZhang or kZhangInverse.
  CameraModelId model = CameraModelId::kZhang;
  // Fix gamma = 0 (OpenCV's model has no skew; CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3 with
  // fix_skew is exactly cv::calibrateCamera's k1,k2 model).
  bool fix_skew = false;
  // false: k1 = k2 = 0 throughout (a distortion-free pinhole with skew).
  bool estimate_distortion = true;
  // Refine each homography by minimising image distances (Zhang, appendix A).
  bool refine_homographies = true;
  // Levenberg-Marquardt iterations of the final refinement.
  int max_iterations = 500;
  // Compute param_stddev from the covariance (ceres::Covariance).
  bool compute_covariance = true;
  // Views need at least this many points (>= 4 for a homography).
  int min_points_per_view = 6;

  // "" if usable, else what is wrong.
  std::string Validate() const;
};

// Homography from plane points (x, y) to pixels, pixels ~ H (x, y, 1)^T, normalised DLT
// then (optionally) refined. Needs >= 4 points, not all collinear; nullopt-like failure
// is a Degenerate status.
Result<Eigen::Matrix3d> EstimateHomography(const std::vector<Eigen::Vector2d>& plane,
                                           const std::vector<Eigen::Vector2d>& pixels, bool refine);

// Closed-form intrinsics (alpha, beta, gamma, u0, v0) from >= 3 homographies (>= 2 with
// zero_skew). Degenerate status when B is not positive definite (e.g. all board poses
// parallel).
Result<Eigen::Matrix<double, 5, 1>> ZhangClosedFormIntrinsics(
    const std::vector<Eigen::Matrix3d>& homographies, bool zero_skew);

// The whole method. `views`: >= 3 views (2 with fix_skew) of the board plane z = 0.
// Errors: InvalidArgument (points off the plane, too few points), Degenerate (too few
// views, a degenerate pose set, a failed refinement).
Result<CalibrationResult> CalibrateZhang(const std::vector<ViewCorrespondences>& views,
                                         int image_width, int image_height,
                                         const ZhangOptions& options = {});

}  // namespace ocelli
