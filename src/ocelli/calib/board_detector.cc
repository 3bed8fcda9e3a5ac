#include "ocelli/calib/board_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace ocelli {

std::string BoardDetectorOptions::Validate() const {
  if (board.inner_cols() < 2 || board.inner_rows() < 2) {
    return "the board needs at least 3x3 squares";
  }
  if (!(board.square_mm > 0)) return "square size must be positive";
  if (board.has_mark) {
    if (board.mark_row < 0 || board.mark_row >= board.squares_y || board.mark_col < 0 ||
        board.mark_col >= board.squares_x) {
      return "the mark's square is outside the board";
    }
    if (!(board.mark_radius_mm > 0) || board.mark_radius_mm > 0.45 * board.square_mm) {
      return "the mark's radius must be in (0, 0.45 square]";
    }
  }
  if (subpix_half_window < 1) return "subpix_half_window must be >= 1";
  return "";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Bilinear grey level at (x, y) (pixel centres at integers); NaN outside the image.
double Sample(const cv::Mat& img, double x, double y) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1)) return kNaN;
  const int x0 = std::min(static_cast<int>(x), img.cols - 2 < 0 ? 0 : img.cols - 2);
  const int y0 = std::min(static_cast<int>(y), img.rows - 2 < 0 ? 0 : img.rows - 2);
  const double fx = x - x0, fy = y - y0;
  auto at = [&](int yy, int xx) { return static_cast<double>(img.at<uint8_t>(yy, xx)); };
  return (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) +
         fy * ((1 - fx) * at(y0 + 1, x0) + fx * at(y0 + 1, x0 + 1));
}

Eigen::Vector2d Apply(const cv::Matx33d& H, double x, double y) {
  const cv::Vec3d p = H * cv::Vec3d(x, y, 1);
  return {p[0] / p[2], p[1] / p[2]};
}

// Mean grey level over a disc of radius r (grid units) around (cx, cy), or over the
// square ring at Chebyshev radius r; NaN if any sample falls outside the image.
double MeanDisc(const cv::Mat& img, const cv::Matx33d& H, double cx, double cy, double r) {
  double sum = 0;
  int n = 0;
  for (int a = 0; a <= 3; ++a) {
    const double rho = r * a / 3.0;
    const int m = a == 0 ? 1 : 8 * a;
    for (int k = 0; k < m; ++k) {
      const double t = 2 * M_PI * k / m;
      const Eigen::Vector2d p = Apply(H, cx + rho * std::cos(t), cy + rho * std::sin(t));
      const double g = Sample(img, p.x(), p.y());
      if (std::isnan(g)) return kNaN;
      sum += g;
      ++n;
    }
  }
  return sum / n;
}

double MeanRing(const cv::Mat& img, const cv::Matx33d& H, double cx, double cy, double r) {
  double sum = 0;
  int n = 0;
  constexpr int kPerSide = 6;
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k < kPerSide; ++k) {
      const double s = -r + 2 * r * k / kPerSide;
      double dx = 0, dy = 0;
      switch (side) {
        case 0: dx = s; dy = -r; break;
        case 1: dx = r; dy = s; break;
        case 2: dx = -s; dy = r; break;
        default: dx = -r; dy = -s; break;
      }
      const Eigen::Vector2d p = Apply(H, cx + dx, cy + dy);
      const double g = Sample(img, p.x(), p.y());
      if (std::isnan(g)) return kNaN;
      sum += g;
      ++n;
    }
  }
  return sum / n;
}

}  // namespace

Result<BoardDetection> OrderBoardCorners(const cv::Mat& gray, const ChessboardSpec& board,
                                         const std::vector<Eigen::Vector2d>& opencv_corners,
                                         double min_mark_margin) {
  const int nc = board.inner_cols(), nr = board.inner_rows();
  if (static_cast<int>(opencv_corners.size()) != nc * nr) {
    return Status::InvalidArgument("expected " + std::to_string(nc * nr) + " corners, got " +
                                   std::to_string(opencv_corners.size()));
  }
  BoardDetection out;
  if (!board.has_mark) {
    out.corners = opencv_corners;
    return out;
  }
  if (gray.type() != CV_8UC1) return Status::InvalidArgument("the image must be 8-bit grey");
  std::vector<Eigen::Vector2d> g = opencv_corners;  // g[a * nc + b]
  auto G = [&](int b, int a) -> const Eigen::Vector2d& { return g[a * nc + b]; };
  // 1. Handedness, measured across the whole grid.
  {
    const Eigen::Vector2d db = G(nc - 1, nr / 2) - G(0, nr / 2);
    const Eigen::Vector2d da = G(nc / 2, nr - 1) - G(nc / 2, 0);
    const double det = db.x() * da.y() - db.y() * da.x();
    if (det > 0) {  // the face (+z) seen gives det < 0: un-mirror b
      std::vector<Eigen::Vector2d> m(g.size());
      for (int a = 0; a < nr; ++a)
        for (int b = 0; b < nc; ++b) m[a * nc + b] = g[a * nc + (nc - 1 - b)];
      g = std::move(m);
    }
  }
  // Homography grid (b, a) -> image.
  std::vector<cv::Point2d> src, dst;
  for (int a = 0; a < nr; ++a) {
    for (int b = 0; b < nc; ++b) {
      src.emplace_back(b, a);
      dst.emplace_back(G(b, a).x(), G(b, a).y());
    }
  }
  const cv::Mat Hm = cv::findHomography(src, dst, 0);
  if (Hm.empty()) return Status::Degenerate("board corners do not fit a homography");
  cv::Matx33d H;
  Hm.convertTo(cv::Mat(3, 3, CV_64F, H.val), CV_64F);

  // Contrast: centres of the inner squares, by parity (the absolute difference does not
  // depend on the unknown rotation).
  double sum[2] = {0, 0};
  int cnt[2] = {0, 0};
  for (int a = 0; a + 1 < nr; ++a) {
    for (int b = 0; b + 1 < nc; ++b) {
      const Eigen::Vector2d p = Apply(H, b + 0.5, a + 0.5);
      const double v = Sample(gray, p.x(), p.y());
      if (std::isnan(v)) continue;
      sum[(a + b) % 2] += v;
      ++cnt[(a + b) % 2];
    }
  }
  if (cnt[0] == 0 || cnt[1] == 0) return Status::Degenerate("board squares not visible");
  const double contrast = std::abs(sum[0] / cnt[0] - sum[1] / cnt[1]);

  // 2. The rotation that puts the mark in its square. True grid (x = j, y = i) ->
  // OpenCV grid (b, a) under rotation k (proper rotations about the grid centre).
  auto map = [&](int k, double x, double y) -> Eigen::Vector2d {
    switch (k) {
      case 0: return {x, y};
      case 1: return {nc - 1 - y, x};
      case 2: return {nc - 1 - x, nr - 1 - y};
      default: return {y, nr - 1 - x};
    }
  };
  const std::vector<int> ks = nc == nr ? std::vector<int>{0, 1, 2, 3} : std::vector<int>{0, 2};
  const double mx = board.mark_col - 0.5, my = board.mark_row - 0.5;
  const double r_disc = 0.5 * board.mark_radius_mm / board.square_mm;
  const double r_ring = 0.5 * (board.mark_radius_mm / board.square_mm + 0.5);
  double best = -std::numeric_limits<double>::infinity(), second = best;
  int best_k = -1, outside = 0;
  for (int k : ks) {
    const Eigen::Vector2d c = map(k, mx, my);
    const double disc = MeanDisc(gray, H, c.x(), c.y(), r_disc);
    const double ring = MeanRing(gray, H, c.x(), c.y(), r_ring);
    // A candidate square outside the image cannot be checked: it counts as no mark.
    const bool out = std::isnan(disc) || std::isnan(ring);
    outside += out ? 1 : 0;
    const double score = out ? 0.0 : disc - ring;
    if (score > best) {
      second = best;
      best = score;
      best_k = k;
    } else if (score > second) {
      second = score;
    }
  }
  if (best_k < 0 || best < min_mark_margin * contrast ||
      best - second < min_mark_margin * contrast) {
    return Status::Degenerate(
        std::string("board found but its mark is not clear") +
        (outside > 0 ? " (a corner square is outside the image)" : "") + " (best " +
        std::to_string(best) + ", next " + std::to_string(second) + ", contrast " +
        std::to_string(contrast) + ")");
  }
  out.corners.resize(g.size());
  for (int i = 0; i < nr; ++i) {
    for (int j = 0; j < nc; ++j) {
      const Eigen::Vector2d ba = map(best_k, j, i);
      out.corners[i * nc + j] = G(static_cast<int>(std::lround(ba.x())),
                                  static_cast<int>(std::lround(ba.y())));
    }
  }
  out.oriented = true;
  out.mark_score = best;
  return out;
}

Result<BoardDetection> DetectBoard(const cv::Mat& image, const BoardDetectorOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return Status::InvalidArgument("board detector: " + e);
  }
  if (image.empty()) return Status::InvalidArgument("empty image");
  cv::Mat gray;
  if (image.type() == CV_8UC1) {
    gray = image;
  } else if (image.type() == CV_8UC3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    return Status::InvalidArgument("the image must be 8-bit grey or BGR");
  }
  const cv::Size pattern(options.board.inner_cols(), options.board.inner_rows());
  std::vector<cv::Point2f> corners;
  bool found = cv::findChessboardCorners(
      gray, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (found) {
    const int w = options.subpix_half_window;
    cv::cornerSubPix(gray, corners, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  } else if (options.use_sb) {
    found = cv::findChessboardCornersSB(gray, pattern, corners,
                                        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE |
                                            cv::CALIB_CB_ACCURACY);
  }
  if (!found || static_cast<int>(corners.size()) != options.board.num_corners()) {
    return Status::NotFound("no " + std::to_string(pattern.width) + "x" +
                            std::to_string(pattern.height) + " chessboard found");
  }
  std::vector<Eigen::Vector2d> pts;
  for (const cv::Point2f& c : corners) pts.emplace_back(c.x, c.y);
  return OrderBoardCorners(gray, options.board, pts, options.min_mark_margin);
}

}  // namespace ocelli
