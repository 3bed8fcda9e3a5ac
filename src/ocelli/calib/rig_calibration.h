// Rig calibration: every camera in one world frame from board poses seen by several
// cameras at once, as in the papers: the world frame is the board at one chosen pose
// (the reference frame).
//
// Steps:
//   1. per camera, Zhang's method (zhang.h) on its own views: intrinsics and the board's
//      pose in that camera for every frame it saw;
//   2. extrinsics: cameras that saw the reference frame get cam_from_world = their
//      cam_from_board of that frame; the others are chained through frames shared with
//      cameras already placed (breadth first); every board pose world_from_board is
//      initialised from the first placed camera that saw it;
//   3. joint bundle adjustment (Ceres, Levenberg-Marquardt) over all cameras' intrinsics
//      and extrinsics and all board poses except the reference one (fixed to identity,
//      which fixes the gauge), minimising every corner's reprojection error in pixels.
// Board frame: chessboard.h (mm).
#pragma once

#include <Eigen/Core>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/calib/calibration_result.h"
#include "ocelli/camera/rig.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

// The board's inner corners seen by one camera in one frame (index order of chessboard.h).
struct BoardObservation {
  int camera = 0;    // index into the cameras given to CalibrateRig
  int frame = 0;     // the same frame number in every camera = the same board pose
  std::string name;  // image file, for reports
  std::vector<Eigen::Vector2d> corners;
};

struct RigCameraInput {
  CameraId id;
  int width = 0;
  int height = 0;
};

struct RigCalibrationOptions {
  ChessboardSpec board;
  // Model of the calibrated cameras: opencv (k1, k2, p1, p2, k3), zhang or zhang_inverse.
  CameraModelId model = CameraModelId::kOpenCV;
  // opencv model: hold k3 = 0 (a 7x7-corner board rarely constrains r^6).
  bool fix_k3 = true;
  // The frame whose board pose is the world; -1 = the lowest frame seen by the most
  // cameras.
  int reference_frame = -1;
  // A camera needs the board in at least this many frames (Zhang needs 3).
  int min_views_per_camera = 3;
  int max_iterations = 300;

  std::string Validate() const;
};

struct RigCalibrationResult {
  Rig rig;  // cameras in input order, cam_from_world in mm
  int reference_frame = -1;
  std::map<int, Rigid3d> world_from_board;  // every frame used
  // Per camera (input order): views used, reprojection RMS (px), residuals per view.
  std::vector<int> camera_num_views;
  std::vector<double> camera_rms_px;
  std::vector<std::vector<ViewResidual>> camera_views;
  double rms_px = 0;  // over every corner of every camera
  // Per camera: the single-camera Zhang calibration that initialised it.
  std::vector<double> initial_rms_px;
};

// Errors (Degenerate): a camera with too few views, a camera that shares no frame with
// the others, a failed Zhang initialisation (with the camera named), a failed adjustment.
Result<RigCalibrationResult> CalibrateRig(const std::vector<RigCameraInput>& cameras,
                                          const std::vector<BoardObservation>& observations,
                                          const RigCalibrationOptions& options = {});

// The calibration JSON of a rig: {"method": "rig", "rms_px", "reference_frame",
// "cameras": [{"id", "model", "views", "rms_px", "intrinsics": {name: value},
// "center_mm": [3]}]}, intrinsics named as in camera_models.h.
nlohmann::json RigCalibrationJson(const RigCalibrationResult& result);
// A plain-text report: one line per camera (views, rms), then each camera's per-image
// residual table.
std::string RigCalibrationTable(const RigCalibrationResult& result);

}  // namespace ocelli
