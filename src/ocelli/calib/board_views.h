// Board views from image files, ready for Zhang's, Tsai's and the rig calibration: what
// `ocelli calibrate intrinsics|rig` (and anything else that calibrates from images)
// runs before the solvers. Images where the board is not found are skipped and named;
// an unreadable image or one of another size is an error naming the file.
#pragma once

#include <string>
#include <vector>

#include "ocelli/calib/board_detector.h"
#include "ocelli/calib/correspondences.h"
#include "ocelli/calib/rig_calibration.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

// A board from its inner-corner counts (OpenCV's convention) and square size. Only the
// papers' board (7x7 inner corners: 8x8 squares) carries the orientation mark, of
// radius 0.3 squares; `no_mark` says a 7x7 board has none.
Result<ChessboardSpec> BoardFromInnerCorners(int cols, int rows, double square_mm, bool no_mark);

struct BoardViews {
  std::vector<ViewCorrespondences> views;  // one per image with the board found
  int width = 0;                           // the images' size
  int height = 0;
  std::vector<std::string> skipped;  // "FILE: why" for images without the board
};

// One camera's views from image files (in the order given).
Result<BoardViews> DetectBoardViews(const std::vector<std::string>& files,
                                    const BoardDetectorOptions& options);

struct RigBoardViews {
  std::vector<RigCameraInput> cameras;         // one per cam<k> folder, sorted by k
  std::vector<BoardObservation> observations;  // every image with the board found
  std::vector<std::string> skipped;
};

// Every camera's views from a frame folder (io/frame_folder.h): frame f of every camera
// shows the same board pose.
Result<RigBoardViews> DetectRigBoardViews(const std::string& frame_folder,
                                          const BoardDetectorOptions& options);

}  // namespace ocelli
