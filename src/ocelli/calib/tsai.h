// Tsai's calibration: R. Y. Tsai, "A versatile camera calibration technique for
// high-accuracy 3D machine vision metrology using off-the-shelf TV cameras and lenses",
// IEEE J. Robotics and Automation 3(4), 1987, following Reg Willson's implementation
// (Tsai-method-v3.0b3, 1995), whose conventions and test data we match:
//
//   p_cam = R p_world + T, R = Rz(Rz) Ry(Ry) Rx(Rx) (angles in radians; WillsonRotation);
//   undistorted sensor (mm):  Xu = f x_c / z_c,  Yu = f y_c / z_c;
//   distorted sensor (mm):    Xu = Xd (1 + kappa1 r^2),  r^2 = Xd^2 + Yd^2;
//   frame buffer (pixels):    Xf = sx Xd / dpx + Cx,  Yf = Yd / dpy + Cy,
//                             dpx = dx Ncx / Nfx, dpy = dy  (TsaiSensor).
// This is TsaiModel of camera_models.h, parameters f_mm, kappa1, cx, cy, sx, dx, dy, ncx, nfx.
//
// Method (Tsai 1987 sec. III; Willson's cc_* and ncc_* routines):
//   stage 1 (radial alignment constraint): with the image centre fixed, the linear
//     system for U = (r1, r2, Tx, r4, r5) / Ty (coplanar, points on z = 0) or
//     (sx r1, sx r2, sx r3, sx Tx, r4, r5, r6) / Ty (non-coplanar) gives |Ty|, its sign
//     (from the point farthest from the centre), R, Tx, and sx (non-coplanar);
//   stage 2: f and Tz by linear least squares ignoring distortion, then f, Tz, kappa1
//     by Levenberg-Marquardt (Willson's "Tz, f, kappa1 optimization", the basic
//     calibration);
//   full optimisation: every parameter at once, f, kappa1, Cx, Cy, sx (non-coplanar only:
//     a plane cannot separate sx from the pose, and Willson fixes it) and the pose.
// Willson's objective for the nonlinear stages is the distance in the undistorted sensor
// plane (mm) between f x_c / z_c and the distortion-corrected measured point
// (cc_full_optimization_error); we minimise the same so his results are reproduced, or
// optionally the distorted image (reprojection) error in pixels.
//
// Several views (a plane seen in several poses) are supported beyond Willson: view 0
// initialises the intrinsics by the two stages, the other views get their poses by PnP,
// and the full optimisation shares the intrinsics across views.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "ocelli/calib/calibration_result.h"
#include "ocelli/calib/correspondences.h"
#include "ocelli/util/status.h"

namespace ocelli {

// Willson's camera constants: sensor element size and counts.
struct TsaiSensor {
  double dx_mm = 0.023;  // centre-to-centre distance of sensor elements along X, mm
  double dy_mm = 0.023;  // ... along Y, mm
  double ncx = 576;      // number of sensor elements along X
  double nfx = 576;      // number of pixels in a frame-buffer line
  double dpx() const { return dx_mm * ncx / nfx; }
  double dpy() const { return dy_mm; }
  std::string Validate() const;
};

enum class TsaiSolver {
  // Willson's chain of MINPACK lmdif stages (tsai_willson.h): his answers, his stopping
  // points. One view, his objective.
  kWillson,
  // One Ceres Levenberg-Marquardt run over everything, to the minimum (several views,
  // either objective).
  kCeres,
};

enum class TsaiObjective {
  kUndistortedSensor,  // Willson's: undistorted sensor-plane distance, mm
  kDistortedImage,     // reprojection error in the captured image, pixels
};

struct TsaiOptions {
  TsaiSensor sensor;
  // Image centre used by stage 1 and kept by the basic calibration (pixels); NaN = the
  // image centre ((W - 1) / 2, (H - 1) / 2). Willson's Photometrics Star I: 258, 204.
  double initial_cx = std::numeric_limits<double>::quiet_NaN();
  double initial_cy = std::numeric_limits<double>::quiet_NaN();
  // Scale factor used by stage 1 for coplanar data (fixed there and in the coplanar full
  // optimisation, as Willson does).
  double coplanar_sx = 1.0;
  // false: stop after the basic calibration (f, Tz, kappa1; Cx, Cy fixed).
  bool full_optimization = true;
  // kWillson is used for one view with Willson's objective; otherwise kCeres.
  TsaiSolver solver = TsaiSolver::kWillson;
  // After Willson's stages, go on with Ceres to the minimum of the objective (his lmdif
  // runs stop at ftol 1e-5, short of it on data with a long f-Tz valley).
  bool refine = false;
  TsaiObjective objective = TsaiObjective::kUndistortedSensor;
  int max_iterations = 1000;
  // Relative cost decrease below which Levenberg-Marquardt stops.
  double function_tolerance = 1e-16;
  // Before the full optimisation, optimise everything but the image centre (Willson's
  // "nic" stage).
  bool nic_stage = false;
  bool compute_covariance = true;

  std::string Validate() const;
};

// R = Rz(rz) * Ry(ry) * Rx(rx), Willson's apply_RPY_transform.
Eigen::Matrix3d WillsonRotation(double rx, double ry, double rz);
// The inverse (rx, ry, rz), radians.
Eigen::Vector3d WillsonAngles(const Eigen::Matrix3d& R);

// Coplanar data are points with z = 0 (all of them); otherwise the points must not be
// coplanar. Errors: InvalidArgument (bad sensor/options, planar points off z = 0, too few
// points), Degenerate (stage 1 has no solution: points through the image centre, f <= 0).
Result<CalibrationResult> CalibrateTsai(const std::vector<ViewCorrespondences>& views,
                                        int image_width, int image_height,
                                        const TsaiOptions& options = {});

}  // namespace ocelli
