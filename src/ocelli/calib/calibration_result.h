// What a single-camera calibration (Zhang or Tsai) returns, its residuals, and the
// report formats: the per-image residual table, the calibration JSON (docs/file-formats.md).
//
// RMS convention (the same as cv::calibrateCamera's return value): rms_px =
// sqrt(sum over points of |projected - observed|^2 / number of points), so a 2-D
// residual counts once, not per coordinate.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/calib/correspondences.h"
#include "ocelli/camera/camera.h"
#include "ocelli/geometry/rigid3.h"

namespace ocelli {

struct ViewResidual {
  std::string name;
  int num_points = 0;
  double rms_px = 0;
  double mean_px = 0;  // mean of |r| (Willson's "mean distorted image plane error")
  double max_px = 0;
  // projected - observed, per point, in the order of the view's correspondences.
  std::vector<Eigen::Vector2d> residuals_px;
};

struct CalibrationResult {
  std::string method;  // "zhang" or "tsai"
  // The calibrated camera: model, parameters, image size. Its cam_from_world is the pose
  // of the first view (the world frame is the board/target at view 0, as in the papers).
  Camera camera;
  // Per view: the board's (target's) pose, cam_from_board, in the units of the points.
  std::vector<Rigid3d> cam_from_board;
  // The closed-form (linear) estimate before the nonlinear refinement, same layout.
  std::vector<double> initial_params;
  // 1-sigma standard deviations of camera.params from the covariance of the final
  // least-squares problem (residual variance times (J^T J)^-1); 0 for fixed
  // parameters; empty if the covariance could not be computed.
  std::vector<double> param_stddev;
  double rms_px = 0;
  std::vector<ViewResidual> views;
  int iterations = 0;
};

// Residuals of `views` under `camera` with per-view poses.
std::vector<ViewResidual> ComputeViewResiduals(const Camera& camera,
                                               const std::vector<Rigid3d>& cam_from_board,
                                               const std::vector<ViewCorrespondences>& views);
// sqrt(sum |r|^2 / N) over all views.
double OverallRms(const std::vector<ViewResidual>& views);

// {"method", "rms_px", "intrinsics": {name: value}, "stddev": {...}, "views": [{"name",
// "R": [9, row-major], "t": [3], "rms_px", "max_px"}]}. Intrinsics are named as in the
// paper (camera_models.h's parameter names; for Tsai the sensor constants too).
nlohmann::json CalibrationJson(const CalibrationResult& result);
// A camera's model parameters by their names in camera_models.h: {"fx": ..., "k1": ...}.
nlohmann::json CameraParamsJson(const Camera& camera);
// A plain-text table: one line per image (name, points, rms, max), then the total.
std::string ResidualTable(const std::vector<ViewResidual>& views);

}  // namespace ocelli
