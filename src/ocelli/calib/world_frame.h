// The world frame of a calibrated rig: origin and floor from points whose world
// coordinates are known, measured with the rig.
//
// Three sources of known points, one method (Umeyama, "Least-squares estimation of
// transformation parameters between two point patterns", PAMI 1991; Eigen::umeyama
// without scale, the rig's scale being the calibration's):
//   - an L-frame of 3 or 4 markers lying on the floor (LFrameSpec), triangulated with the
//     rig and labelled by their distances (every assignment tried, the best fit kept);
//   - the chessboard lying on the floor: its inner corners triangulated with the rig; the
//     world is then the board face up with its squares centred on the origin (the
//     convention of `ocelli calibrate rig`'s reference view, sim/board_views.h);
//   - three or more points the user knows in a frame of their own (a robot base, a CMM
//     datum), measured with the rig (e.g. tracked marker positions).
// The rig is then moved into that frame: cam_from_new = cam_from_old * old_from_new.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/geometry/rigid3.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

// An L-frame: its markers' centres in the world it defines (mm). The default: 20 mm balls
// resting on the floor (centres at z = 10), the corner one over the origin, two more along
// +x (the long arm, 200 and 500 mm) and one along +y (300 mm).
struct LFrameSpec {
  std::vector<Eigen::Vector3d> markers_mm = {{0, 0, 10}, {200, 0, 10}, {500, 0, 10}, {0, 300, 10}};
  std::string Validate() const;
};

struct PointAlignment {
  Rigid3d target_from_source;
  double rms_mm = 0;  // of the aligned points
  double worst_mm = 0;
  // For unlabelled alignments: source index of each target point.
  std::vector<int> source_of_target;
};

// Rigid least-squares fit of labelled points, target_i ~ target_from_source * source_i.
// Degenerate: fewer than 3 points, or all on a line.
Result<PointAlignment> AlignPoints(const std::vector<Eigen::Vector3d>& source,
                                   const std::vector<Eigen::Vector3d>& target);

// The same with the labels unknown: every assignment of source points (>= target.size())
// to the target points is tried, the smallest RMS wins.
Result<PointAlignment> AlignUnlabelled(const std::vector<Eigen::Vector3d>& source,
                                       const std::vector<Eigen::Vector3d>& target);

// Markers seen as unlabelled blobs in several cameras of a calibrated rig (blobs_px per
// rig camera, in rig order), triangulated: every pair of blobs of two cameras whose
// rays meet is kept if at least min_cameras cameras see a blob within tol_px of its
// projection, then re-triangulated from all of them; duplicates (closer than
// merge_mm) merged.
std::vector<Eigen::Vector3d> TriangulateBlobs(
    const Rig& rig, const std::vector<std::vector<Eigen::Vector2d>>& blobs_px, double tol_px = 2.0,
    int min_cameras = 3, double merge_mm = 5.0);

// The board's inner corners in the world of a board lying on the floor (face up, its
// squares centred on the origin).
std::vector<Eigen::Vector3d> FloorBoardCornersInWorld(const ChessboardSpec& board);

// The rig in the new frame: cam_from_new = cam_from_old * new_from_old^-1; world_frame set
// to `note`.
Rig TransformRig(const Rig& rig, const Rigid3d& new_from_old, const std::string& note);

}  // namespace ocelli
