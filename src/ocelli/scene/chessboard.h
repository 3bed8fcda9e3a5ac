// The calibration board of the papers: 8x8 squares of 20 mm (7x7 = 49 inner corners)
// with a circular mark that fixes its orientation. Shared by the renderer (sim) and the
// board detector (calib), so both agree on the geometry.
//
// Board frame (mm): the board is the plane z = 0; x runs along the columns, y along the
// rows; the origin is inner corner (row 0, col 0). Inner corner (i, j), i, j in
// [0, inner_rows) x [0, inner_cols), is at (j * square_mm, i * square_mm, 0) and has
// index i * inner_cols + j (row-major): the order every detector must return.
// Square (r, c), r in [0, squares_y), c in [0, squares_x), spans
// x in [(c - 1) s, c s], y in [(r - 1) s, r s]; it is black when (r + c) is even.
// The mark is a white disc of radius mark_radius_mm centred in square (mark_row,
// mark_col) (black), which makes the corner order unique under any rotation of the board.
// A white margin of margin_mm surrounds the squares (OpenCV's detectors need it).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace ocelli {

struct ChessboardSpec {
  int squares_x = 8;
  int squares_y = 8;
  double square_mm = 20.0;
  bool has_mark = true;
  int mark_row = 0;
  int mark_col = 0;
  double mark_radius_mm = 4.0;
  double margin_mm = 20.0;

  int inner_cols() const { return squares_x - 1; }
  int inner_rows() const { return squares_y - 1; }
  int num_corners() const { return inner_cols() * inner_rows(); }

  Eigen::Vector3d CornerInBoard(int index) const {
    const int i = index / inner_cols(), j = index % inner_cols();
    return Eigen::Vector3d(j * square_mm, i * square_mm, 0.0);
  }
  std::vector<Eigen::Vector3d> CornersInBoard() const {
    std::vector<Eigen::Vector3d> out;
    out.reserve(num_corners());
    for (int k = 0; k < num_corners(); ++k) out.push_back(CornerInBoard(k));
    return out;
  }
  // Centre of the mark in board coordinates.
  Eigen::Vector3d MarkInBoard() const {
    return Eigen::Vector3d((mark_col - 0.5) * square_mm, (mark_row - 0.5) * square_mm, 0.0);
  }
  // Reflectance in [0, 1] at a board point (x, y); outside board + margin: -1.
  double ReflectanceAt(double x, double y) const {
    const double s = square_mm;
    const double x0 = -s, y0 = -s, x1 = (squares_x - 1) * s, y1 = (squares_y - 1) * s;
    if (x < x0 - margin_mm || x > x1 + margin_mm || y < y0 - margin_mm || y > y1 + margin_mm) {
      return -1.0;
    }
    if (x < x0 || x >= x1 || y < y0 || y >= y1) return 1.0;  // white margin
    if (has_mark) {
      const Eigen::Vector3d m = MarkInBoard();
      const double dx = x - m.x(), dy = y - m.y();
      if (dx * dx + dy * dy <= mark_radius_mm * mark_radius_mm) return 1.0;
    }
    const int c = static_cast<int>((x - x0) / s), r = static_cast<int>((y - y0) / s);
    return ((r + c) % 2 == 0) ? 0.0 : 1.0;
  }
};

}  // namespace ocelli
