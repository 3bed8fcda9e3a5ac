// Planning calibration board views for a rig: where the board can be put so that a
// camera sees it well enough for the board detector. Used by the rig calibration's tests
// and by the control app's calibration from simulated cameras.
#pragma once

#include <Eigen/Geometry>
#include <random>

#include "ocelli/camera/camera.h"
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

}  // namespace ocelli
