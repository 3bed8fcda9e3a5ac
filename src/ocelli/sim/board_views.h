// Planning calibration board views for a rig: where the board can be put so that a
// camera sees it well enough for the board detector. Used by the rig calibration's tests
// and by the control app's calibration from simulated cameras.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/camera/rig.h"
#include "ocelli/geometry/rigid3.h"
#include "ocelli/scene/chessboard.h"

namespace ocelli {

// The centre of the board's squares, in the board frame (scene/chessboard.h).
Eigen::Vector3d BoardCentreInBoard(const ChessboardSpec& board);

// The camera sees the printed face (a real board's back is blank) at most
// max_oblique_deg from face-on, with the squares and half the white margin inside the
// image (the detector needs the quiet zone).
bool CameraSeesBoard(const Camera& camera, const ChessboardSpec& board,
                     const Rigid3d& world_from_board, double max_oblique_deg);

// A tilt of [min_deg, max_deg] about a random axis in the board's plane.
Eigen::Quaterniond RandomBoardTilt(std::mt19937_64& rng, double min_deg, double max_deg);

// The world of a rig calibrated from board views: the board of view 0 (the reference
// view), face up with its squares centred on the origin.
Rigid3d WorldFromReferenceBoard(const ChessboardSpec& board);

// The views docs/calibration.md asks for ("How to take the views"): each camera gets
// close views that fill much of its image at strong tilts (its intrinsics), and the
// board is moved through the whole common volume, turned and tilted, seen by several
// cameras at once (their relative poses, and each camera's focal length against its
// distance: boards at many depths along a camera's axis, placed by the other cameras,
// separate the two).
struct BoardViewDesign {
  int n_close = 20;  // per camera, close_min_mm..close_max_mm from it
  double close_min_mm = 400, close_max_mm = 600;
  double close_tilt_min_deg = 30, close_tilt_max_deg = 55;
  // Views in the common volume (view 0: the reference, face up at the origin), centres
  // in +-lateral x +-lateral x [z_min, z_max] mm, tilted up to shared_tilt_deg; a view
  // is kept if at least two cameras see it.
  int n_shared = 100;
  double shared_lateral_mm = 250, shared_z_min_mm = -150, shared_z_max_mm = 200;
  double shared_tilt_deg = 40;
  double max_oblique_deg = 65;  // a camera sees a board only this far from face-on
};

struct PlannedBoardView {
  int frame = 0;  // shared views 0..n_shared-1, camera c's close views 1000 (c + 1) + k
  Rigid3d world_from_board;
  std::vector<int> cameras;  // indices into the rig of the cameras that see it
};

// The shared views first (the reference one at the head), then each camera's close
// views in camera order.
std::vector<PlannedBoardView> PlanBoardViews(const Rig& rig, const ChessboardSpec& board,
                                             const BoardViewDesign& design, uint64_t seed);

// The same views in the order a user would take them: the reference first, then shared
// and close views interleaved, so every prefix of the plan already serves every camera.
std::vector<PlannedBoardView> InterleaveBoardViews(const std::vector<PlannedBoardView>& plan,
                                                   size_t num_cameras);

}  // namespace ocelli
