// A picture of where in the volume a wand calibration saw the wand, for the person who
// waves it: a top view and a side view of the room, each cell of the floor plan (or of
// the wall) coloured by how many wand markers fell into the column of space above (or in
// front of) it, and by how many cameras kept the wand there on average; the cameras are
// drawn where the calibration put them, looking where it says they look. Empty cells are
// where to wave next.
//
// The calibration's world is the root camera's frame, which has no up; the views are of a
// levelled frame instead: up is opposite to the cameras' mean viewing direction (cameras
// around a room look down into it), x is the root camera's x axis laid level, the origin
// is the mean of the wand's samples. Axes are in metres of that frame.
#pragma once

#include <opencv2/core.hpp>

#include "ocelli/calib/wand_calibration.h"
#include "ocelli/geometry/rigid3.h"

namespace ocelli {

struct WandCoverageOptions {
  double cell_m = 0.1;  // cell edge of the views' grids
  // The levelled frame of the views (see above) from the calibration's world; nullopt:
  // computed as described above.
  std::optional<Rigid3d> view_from_world;
};

// The levelled frame described above for a calibration's result.
Rigid3d LevelledViewFrame(const WandCalibrationResult& result);

// BGR image: top view and side view (columns) of the samples per cell and of the cameras
// per sample (rows), each with its colour scale.
cv::Mat DrawWandCoverage(const WandCalibrationResult& result,
                         const WandCoverageOptions& options = {});

}  // namespace ocelli
