#include "ocelli/calib/board_detector.h"

#include <ceres/ceres.h>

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
  if (!(model_fit_max_radius_px >= 2)) return "model_fit_max_radius_px must be >= 2";
  if (!(model_fit_blur_sigma_px >= 0)) return "model_fit_blur_sigma_px must be >= 0";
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
        case 0:
          dx = s;
          dy = -r;
          break;
        case 1:
          dx = r;
          dy = s;
          break;
        case 2:
          dx = -s;
          dy = r;
          break;
        default:
          dx = -r;
          dy = -s;
          break;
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

// Residuals of the corner model over a set of pixels. Parameters: p (2), A (4, row-major),
// m, c, s (3).
struct CornerModelCost {
  const std::vector<Eigen::Vector2d>* xy;
  const std::vector<double>* grey;
  template <typename T>
  bool operator()(const T* p, const T* A, const T* mcs, T* r) const {
    for (size_t i = 0; i < xy->size(); ++i) {
      const T dx = T((*xy)[i].x()) - p[0], dy = T((*xy)[i].y()) - p[1];
      const T u1 = A[0] * dx + A[1] * dy, u2 = A[2] * dx + A[3] * dy;
      r[i] = mcs[0] + mcs[1] * tanh(u1 / mcs[2]) * tanh(u2 / mcs[2]) - T((*grey)[i]);
    }
    return true;
  }
};

}  // namespace

namespace {

// One fit of the corner model to the pixels of `smooth` within `radius` of `centre`;
// false if the window leaves the image or the solver fails. p, A, mcs: in/out.
bool FitCornerModel(const cv::Mat& smooth, const Eigen::Vector2d& centre, double radius,
                    double p[2], double A[4], double mcs[3]) {
  const int x0 = static_cast<int>(std::floor(centre.x() - radius));
  const int x1 = static_cast<int>(std::ceil(centre.x() + radius));
  const int y0 = static_cast<int>(std::floor(centre.y() - radius));
  const int y1 = static_cast<int>(std::ceil(centre.y() + radius));
  if (x0 < 0 || y0 < 0 || x1 >= smooth.cols || y1 >= smooth.rows) return false;
  std::vector<Eigen::Vector2d> xy;
  std::vector<double> grey;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if ((Eigen::Vector2d(x, y) - centre).squaredNorm() > radius * radius) continue;
      xy.emplace_back(x, y);
      grey.push_back(smooth.at<float>(y, x));
    }
  }
  ceres::Problem problem;
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<CornerModelCost, ceres::DYNAMIC, 2, 4, 3>(
          new CornerModelCost{&xy, &grey}, static_cast<int>(xy.size())),
      nullptr, p, A, mcs);
  problem.SetParameterLowerBound(mcs, 2, 1e-4);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return summary.IsSolutionUsable();
}

}  // namespace

std::vector<Eigen::Vector2d> RefineCornersByModelFit(const cv::Mat& gray, int nc, int nr,
                                                     const std::vector<Eigen::Vector2d>& corners,
                                                     double max_radius_px, double blur_sigma_px,
                                                     const std::vector<int>& near_mark) {
  std::vector<Eigen::Vector2d> out = corners;
  if (gray.type() != CV_8UC1 || static_cast<int>(corners.size()) != nc * nr) return out;
  // A slight blur makes the image smooth at the pixel scale like the model: without it
  // the pixel-integrated edges lock the fitted corner towards the pixel grid (errors of
  // 0.03-0.05 px on the simulator's boards; 0.01 px with it).
  cv::Mat smooth;
  gray.convertTo(smooth, CV_32F);
  if (blur_sigma_px > 0) cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), blur_sigma_px);
  auto at = [&](int a, int b) -> const Eigen::Vector2d& { return corners[a * nc + b]; };
  auto is_near_mark = [&](int k) {
    return std::find(near_mark.begin(), near_mark.end(), k) != near_mark.end();
  };
  // The corners of the mark's square come last: cornerSubPix's window may have reached
  // the disc, so they start from the homography of the others (refined) instead.
  cv::Matx33d H;
  for (int stage = 0; stage < (near_mark.empty() ? 1 : 2); ++stage) {
    if (stage == 1) {
      std::vector<cv::Point2d> src, dst;
      for (int k = 0; k < nc * nr; ++k) {
        if (is_near_mark(k)) continue;
        src.emplace_back(k % nc, k / nc);
        dst.emplace_back(out[k].x(), out[k].y());
      }
      const cv::Mat Hm = cv::findHomography(src, dst, 0);
      if (Hm.empty()) break;
      Hm.convertTo(cv::Mat(3, 3, CV_64F, H.val), CV_64F);
    }
    for (int a = 0; a < nr; ++a) {
      for (int b = 0; b < nc; ++b) {
        const bool by_mark = is_near_mark(a * nc + b);
        if (by_mark != (stage == 1)) continue;
        const Eigen::Vector2d p0 = by_mark ? Apply(H, b, a) : at(a, b);
        // Grid -> image Jacobian from the neighbours (one-sided at the edges).
        const int b0 = std::max(b - 1, 0), b1 = std::min(b + 1, nc - 1);
        const int a0 = std::max(a - 1, 0), a1 = std::min(a + 1, nr - 1);
        Eigen::Matrix2d J;
        J.col(0) = (at(a, b1) - at(a, b0)) / (b1 - b0);
        J.col(1) = (at(a1, b) - at(a0, b)) / (a1 - a0);
        if (!(std::abs(J.determinant()) > 1e-6)) continue;
        double dmin = std::numeric_limits<double>::infinity();
        for (const auto& [ea, eb] :
             {std::pair{0, 1}, std::pair{0, -1}, std::pair{1, 0}, std::pair{-1, 0}}) {
          if (a + ea < 0 || a + ea >= nr || b + eb < 0 || b + eb >= nc) continue;
          dmin = std::min(dmin, (at(a + ea, b + eb) - p0).norm());
        }
        // Within 0.4 of the nearest neighbour's distance only the corner's own two edges
        // are seen (the mark's disc is >= 0.5 square away from its corner).
        const double radius = std::min((by_mark ? 0.3 : 0.4) * dmin, max_radius_px);
        if (!(radius >= 2.0)) continue;
        const Eigen::Matrix2d Ainv = J.inverse();
        double p[2] = {p0.x(), p0.y()};
        double A[4] = {Ainv(0, 0), Ainv(0, 1), Ainv(1, 0), Ainv(1, 1)};
        // Contrast and its sign: the grey level a quarter square along +b +a (u1, u2 > 0)
        // against the one along +b -a.
        const Eigen::Vector2d q1 = p0 + 0.25 * (J.col(0) + J.col(1)),
                              q2 = p0 + 0.25 * (J.col(0) - J.col(1));
        const double g1 = Sample(gray, q1.x(), q1.y()), g2 = Sample(gray, q2.x(), q2.y());
        if (std::isnan(g1) || std::isnan(g2)) continue;
        double mcs[3] = {0.5 * (g1 + g2), 0.5 * (g1 - g2), 1.0 / dmin};
        // The window is centred on the current estimate: refit until it stops moving (a
        // start pulled off by the mark recentres in one or two passes).
        Eigen::Vector2d centre = p0;
        bool ok = false;
        for (int pass = 0; pass < 4; ++pass) {
          ok = FitCornerModel(smooth, centre, radius, p, A, mcs);
          if (!ok) break;
          const Eigen::Vector2d pf(p[0], p[1]);
          const double moved = (pf - centre).norm();
          centre = pf;
          if (moved < 0.02) break;
        }
        if (ok && (centre - p0).norm() < 0.25 * dmin) out[a * nc + b] = centre;
      }
    }
  }
  return out;
}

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
      case 0:
        return {x, y};
      case 1:
        return {nc - 1 - y, x};
      case 2:
        return {nc - 1 - x, nr - 1 - y};
      default:
        return {y, nr - 1 - x};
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
    return Status::Degenerate(std::string("board found but its mark is not clear") +
                              (outside > 0 ? " (a corner square is outside the image)" : "") +
                              " (best " + std::to_string(best) + ", next " +
                              std::to_string(second) + ", contrast " + std::to_string(contrast) +
                              ")");
  }
  out.corners.resize(g.size());
  for (int i = 0; i < nr; ++i) {
    for (int j = 0; j < nc; ++j) {
      const Eigen::Vector2d ba = map(best_k, j, i);
      out.corners[i * nc + j] =
          G(static_cast<int>(std::lround(ba.x())), static_cast<int>(std::lround(ba.y())));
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
    found = cv::findChessboardCornersSB(
        gray, pattern, corners,
        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  if (!found || static_cast<int>(corners.size()) != options.board.num_corners()) {
    return Status::NotFound("no " + std::to_string(pattern.width) + "x" +
                            std::to_string(pattern.height) + " chessboard found");
  }
  std::vector<Eigen::Vector2d> pts;
  for (const cv::Point2f& c : corners) pts.emplace_back(c.x, c.y);
  Result<BoardDetection> det = OrderBoardCorners(gray, options.board, pts, options.min_mark_margin);
  if (!det.ok() || !options.model_fit) return det;
  // Refined in the board's order, so the corners of the mark's square are known.
  std::vector<int> near_mark;
  const ChessboardSpec& b = options.board;
  if (det->oriented) {
    for (int i : {b.mark_row - 1, b.mark_row}) {
      for (int j : {b.mark_col - 1, b.mark_col}) {
        if (i >= 0 && i < b.inner_rows() && j >= 0 && j < b.inner_cols())
          near_mark.push_back(i * b.inner_cols() + j);
      }
    }
  }
  det->corners = RefineCornersByModelFit(gray, b.inner_cols(), b.inner_rows(), det->corners,
                                         options.model_fit_max_radius_px,
                                         options.model_fit_blur_sigma_px, near_mark);
  return det;
}

}  // namespace ocelli
