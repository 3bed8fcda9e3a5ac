// Chessboard detection with a unique corner order: the papers' 8x8-square board
// (sim/chessboard.h) whose circular mark fixes the orientation, and plain boards of any
// size for other users.
//
// Corners come from OpenCV (findChessboardCorners + cornerSubPix, then our model fit of
// each corner, RefineCornersByModelFit; falling back to findChessboardCornersSB). OpenCV's order
// depends on how the board lies in the image (it may start at any corner and traverse rows or
// columns, mirrored or not); with a mark we reorder so that index i * inner_cols + j is always
// inner corner (i, j) of chessboard.h, whatever the in-plane rotation:
//   1. handedness: the printed face is the board's +z side (the simulator renders the
//      board face up, +z towards the viewer), so a camera seeing the face sees
//      det[d(corner)/dj, d(corner)/di] < 0 in the image; an OpenCV order with the other
//      sign is a mirrored traversal and is un-mirrored first;
//   2. rotation: of the 4 (square boards) or 2 (others) rotations of the grid, the one
//      that puts a bright disc in the middle of square (mark_row, mark_col) wins; the
//      image is sampled through the homography grid -> image fitted to all corners.
// Without a mark (ChessboardSpec::has_mark = false) OpenCV's order is returned as is.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ocelli/scene/chessboard.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct BoardDetectorOptions {
  ChessboardSpec board;
  // The classic cv::findChessboardCorners refined by cornerSubPix comes first (on the
  // simulator's boards it is within 0.1 px, findChessboardCornersSB within 0.3-0.6 px);
  // when it fails, findChessboardCornersSB is tried if use_sb.
  bool use_sb = true;
  // cornerSubPix half window (pixels) for the classic detector.
  int subpix_half_window = 5;
  // After cornerSubPix (or findChessboardCornersSB), fit a model of the blurred checker
  // corner to each corner's neighbourhood (RefineCornersByModelFit). On the simulator's
  // boards it brings the corner error from 0.04-0.05 px (cornerSubPix: its window reaches
  // other edges on small or oblique squares, and the mark) to 0.01 px per axis.
  bool model_fit = true;
  // The fit's window radius: at most this (pixels), and the image is smoothed by a
  // Gaussian of this sigma (pixels) first (see RefineCornersByModelFit).
  double model_fit_max_radius_px = 12.0;
  double model_fit_blur_sigma_px = 1.0;
  // The mark must beat the other candidate squares by this fraction of the board's
  // black/white contrast.
  double min_mark_margin = 0.25;

  std::string Validate() const;
};

struct BoardDetection {
  // Pixel of every inner corner, index i * inner_cols + j (chessboard.h); distorted image,
  // origin at the centre of the top-left pixel (OpenCV's convention).
  std::vector<Eigen::Vector2d> corners;
  bool oriented = false;  // true when the mark fixed the order
  double mark_score = 0;  // the winning square's disc - ring contrast, grey levels
};

// NotFound: no board in the image; Degenerate: a board whose mark could not be told
// apart (the order would be a guess); InvalidArgument: not an 8-bit grey image.
Result<BoardDetection> DetectBoard(const cv::Mat& gray, const BoardDetectorOptions& options);

// Step 1-2 on corners already found (in any of OpenCV's orders, row-major in an
// inner_cols x inner_rows grid). Exposed for tests and for other corner sources.
Result<BoardDetection> OrderBoardCorners(const cv::Mat& gray, const ChessboardSpec& board,
                                         const std::vector<Eigen::Vector2d>& opencv_corners,
                                         double min_mark_margin = 0.25);

// Refines corners (row-major in an inner_cols x inner_rows grid) by fitting, around each
// corner, I(x) = m + c tanh(u1 / s) tanh(u2 / s) with u = A (x - p), the blurred image of
// a checker corner at p under the local affine map A (initialised from the neighbouring
// corners), to the grey levels of the image smoothed by a Gaussian of blur_sigma_px,
// within a disc of 0.4 times the distance to the nearest neighbouring corner (at most
// max_radius_px), recentred on the estimate until it stops moving. The model and the
// true corner are both point-symmetric about p, so a wrong edge profile does not move p;
// the smoothing removes the pixel-grid locking of a sharp, pixel-integrated edge.
// near_mark: indices of the corners of the mark's square (their window is 0.3 times the
// distance and they start from the homography of the other, refined, corners, since
// cornerSubPix may have been pulled towards the disc). A corner whose fit fails, whose
// window leaves the image, or that moves more than a quarter of the distance to its
// neighbour keeps its input position.
std::vector<Eigen::Vector2d> RefineCornersByModelFit(const cv::Mat& gray, int inner_cols,
                                                     int inner_rows,
                                                     const std::vector<Eigen::Vector2d>& corners,
                                                     double max_radius_px = 12.0,
                                                     double blur_sigma_px = 1.0,
                                                     const std::vector<int>& near_mark = {});

}  // namespace ocelli
