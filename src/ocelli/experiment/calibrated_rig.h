// The rig calibrated from a board scenario's rendered images, as the papers did it before
// their accuracy table: every camera by Zhang's method or by Tsai's, all in one world,
// then the world step (the board of one frame lying on the floor, its corners
// triangulated and aligned with the floor board's, calib/world_frame.h) so the errors
// are measured in the simulator's world.
//
//   zhang: calib/rig_calibration.h with Zhang's radial model (k1, k2): Zhang per camera,
//          then the joint adjustment of every camera and board pose;
//   tsai:  calib/tsai.h per camera over all its views (Tsai's single kappa1, the sensor
//          constants of the papers' cameras), each camera placed by its own view of the
//          world frame's board: the papers' procedure, no joint adjustment.
#pragma once

#include <string>

#include "ocelli/calib/tsai.h"
#include "ocelli/camera/rig.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

enum class BoardRigMethod { kZhang, kTsai };

struct BoardRigOptions {
  BoardRigMethod method = BoardRigMethod::kZhang;
  // The frame whose board lies on the floor (the world step's).
  int world_frame = 0;
  // The papers' PixeLINK PL-A741: 6.7 um pixels, 640 wide.
  TsaiSensor tsai_sensor = {0.0067, 0.0067, 640, 640};
};

struct BoardRig {
  Rig rig;                      // in the world of the floor board
  double rms_px = 0;            // reprojection RMS of the calibration, every corner
  double world_fit_rms_mm = 0;  // the world step's alignment
  int views = 0;                // board images used
};

// `frame_folder`: DIR/cam<k>/<frame>.png of a board scenario (ocelli sim), DIR/rig.yaml
// only for the image sizes and camera ids.
Result<BoardRig> CalibrateRigFromBoardImages(const std::string& frame_folder,
                                             const ChessboardSpec& board,
                                             const BoardRigOptions& options);

}  // namespace ocelli
