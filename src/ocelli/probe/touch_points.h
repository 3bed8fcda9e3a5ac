// Touch points: where the stylus tip rested on the part. Two ways to take them:
//
//   dwell: the tip's speed stays below `dwell_speed_mm_per_s` for at least `dwell_s`;
//       one point per dwell, the mean tip over it (its first and last `trim_s` left
//       out, where the hand was still settling or already leaving). The speed at pose i
//       is the tip's displacement between the poses `speed_window_s` apart around it,
//       divided by their time apart: a single frame's noise (~0.1 mm at 30 fps) would
//       read as several mm/s.
//   command: the user said "take it now" at a time (or a frame): the mean tip over the
//       `command_window_s` before it, as the control app or a live command would take it.
//
// Each point keeps its spread (the tip's RMS distance from the mean over the poses
// averaged) and the stylus shaft's mean direction (from the tip towards the body origin,
// world frame): the side of the surface the stylus was on, which fits use to put the
// surface on the far side of the tip ball.
//
// touches.csv: `touch,time_s,x_mm,y_mm,z_mm,sd_mm,n_poses,duration_s,shaft_x,shaft_y,shaft_z`
// (time_s the middle of the poses averaged).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/probe/stylus.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct TouchPoint {
  int index = 0;
  double time_s = 0;
  Eigen::Vector3d tip_mm = Eigen::Vector3d::Zero();  // the tip ball's centre, world
  double sd_mm = 0;
  int n_poses = 0;
  double duration_s = 0;  // of the poses averaged
  Eigen::Vector3d shaft_dir = Eigen::Vector3d::UnitZ();
};

struct DwellOptions {
  double dwell_speed_mm_per_s = 5;  // slower than this is resting
  double dwell_s = 0.3;             // for at least this long
  double speed_window_s = 0.2;      // the speed is measured over this span
  double trim_s = 0.05;             // left out at each end of a dwell
  // A gap in the poses longer than this (the stylus not seen) ends a dwell, s.
  double max_gap_s = 0.2;
  std::string Validate() const;
};

// The tips of every pose (R_i tip + t_i), in pose order.
std::vector<Eigen::Vector3d> TipPositions(const std::vector<StylusPose>& poses,
                                          const StylusTip& tip);

// Poses in time order. InvalidArgument for bad options or poses out of time order.
Result<std::vector<TouchPoint>> TouchPointsFromDwells(const std::vector<StylusPose>& poses,
                                                      const StylusTip& tip,
                                                      const DwellOptions& options = {});

// One point per command time; InvalidArgument if no pose lies in the window before one.
Result<std::vector<TouchPoint>> TouchPointsAtTimes(const std::vector<StylusPose>& poses,
                                                   const StylusTip& tip,
                                                   const std::vector<double>& times_s,
                                                   double command_window_s = 0.2);
// The same with frames: the time of the pose of that frame.
Result<std::vector<TouchPoint>> TouchPointsAtFrames(const std::vector<StylusPose>& poses,
                                                    const StylusTip& tip,
                                                    const std::vector<int64_t>& frames,
                                                    double command_window_s = 0.2);

std::string TouchesCsvHeader();
Status WriteTouchesCsv(const std::string& path, const std::vector<TouchPoint>& touches);
// A touches.csv; or any CSV whose header names x, y, z (or x_mm, y_mm, z_mm) columns,
// the shaft then unknown (zero). Errors "file:line: reason".
Result<std::vector<TouchPoint>> ReadTouchesCsv(const std::string& path);

}  // namespace ocelli
