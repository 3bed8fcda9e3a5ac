// The oriented board: corners in chessboard.h's order under any rotation, on boards
// rendered by the simulator (truth: the projected corners).
#include "ocelli/calib/board_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "ocelli/sim/render.h"

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180;

Camera TestCamera() {
  Camera cam;
  cam.model_id = CameraModelId::kOpenCV;
  cam.width = 640;
  cam.height = 480;
  cam.params = {1190, 1190.5, 322.6, 237.7, -0.08, 0.05, 4e-4, -2e-4, 0};
  // Above the board (which lies face up, +z), looking down at it from 700 mm.
  cam.cam_from_world = LookAt({80, -350, 600}, {60, 60, 0}, {0, 0, 1});
  return cam;
}

// The board turned by `spin` about its normal (through its centre) and tilted.
Rigid3d BoardPose(double spin_deg, double tilt_x_deg, double tilt_y_deg) {
  const ChessboardSpec b;
  const Eigen::Vector3d centre(0.5 * (b.squares_x - 2) * b.square_mm,
                               0.5 * (b.squares_y - 2) * b.square_mm, 0);
  const Eigen::Quaterniond R(Eigen::AngleAxisd(tilt_y_deg * kDeg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(tilt_x_deg * kDeg, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(spin_deg * kDeg, Eigen::Vector3d::UnitZ()));
  return Rigid3d(R, Eigen::Vector3d(60, 60, 0) - R * centre);
}

double WorstError(const Camera& cam, const Rigid3d& world_from_board,
                  const std::vector<Eigen::Vector2d>& corners) {
  const ChessboardSpec board;
  double worst = 0;
  for (int k = 0; k < board.num_corners(); ++k) {
    const Eigen::Vector2d uv = *cam.ImgFromWorld(world_from_board * board.CornerInBoard(k));
    worst = std::max(worst, (uv - corners[k]).norm());
  }
  return worst;
}

// Truth: corner k is where corner k of the board projects, for every in-plane rotation
// (0/90/180/270 and in between) and tilt; noise of 1 grey level as the simulator's
// paper-board scenario has.
TEST(BoardDetector, OrderIsUniqueUnderRotation) {
  const Camera cam = TestCamera();
  BoardDetectorOptions opts;
  RenderOptions ro;
  ro.background = 60;
  ro.noise_sigma = 1.0;
  std::mt19937_64 rng(42);
  int n = 0;
  double worst_all = 0;
  for (double spin : {0.0, 90.0, 180.0, 270.0, 37.0, 143.0, -115.0}) {
    for (const auto& tilt : {std::pair{0.0, 0.0}, std::pair{20.0, -10.0}, std::pair{-15.0, 25.0}}) {
      const Rigid3d pose = BoardPose(spin, tilt.first, tilt.second);
      const cv::Mat img = RenderBoard(cam, opts.board, pose, ro, &rng);
      Result<BoardDetection> d = DetectBoard(img, opts);
      ASSERT_TRUE(d.ok()) << "spin " << spin << ": " << d.status().message();
      EXPECT_TRUE(d->oriented);
      const double worst = WorstError(cam, pose, d->corners);
      // A wrong order is off by a square (about 30 px here); the corners themselves,
      // cornerSubPix then the corner model fit, are within 0.15 px at worst (measured:
      // 0.099 px over these 21 views, the RMS about 0.01 px; cornerSubPix alone: 0.1-0.25 px
      // where edges run along the pixel grid).
      EXPECT_LT(worst, 0.15) << "spin " << spin << " tilt " << tilt.first << "," << tilt.second;
      worst_all = std::max(worst_all, worst);
      ++n;
    }
  }
  EXPECT_EQ(n, 21);
  std::printf("worst corner error over 21 rendered views: %.4f px\n", worst_all);
}

// OpenCV may start anywhere and traverse rows or columns, mirrored or not: all 8 orders
// of the same corners give the same answer.
TEST(BoardDetector, EveryOpenCVOrderGivesTheSameOrder) {
  const Camera cam = TestCamera();
  const ChessboardSpec board;
  RenderOptions ro;
  ro.background = 60;
  const Rigid3d pose = BoardPose(63, 10, 5);
  const cv::Mat img = RenderBoard(cam, board, pose, ro, nullptr);
  std::vector<Eigen::Vector2d> truth;
  for (int k = 0; k < board.num_corners(); ++k) {
    truth.push_back(*cam.ImgFromWorld(pose * board.CornerInBoard(k)));
  }
  const int N = board.inner_cols();
  for (int sym = 0; sym < 8; ++sym) {
    std::vector<Eigen::Vector2d> perm(truth.size());
    for (int a = 0; a < N; ++a) {
      for (int b = 0; b < N; ++b) {
        // OpenCV's (b, a) <- the truth's (j, i) under rotation sym % 4, transposed if >= 4.
        int j = b, i = a;
        for (int r = 0; r < sym % 4; ++r) {
          const int t = j;
          j = N - 1 - i;
          i = t;
        }
        if (sym >= 4) std::swap(i, j);
        perm[a * N + b] = truth[i * N + j];
      }
    }
    Result<BoardDetection> d = OrderBoardCorners(img, board, perm);
    ASSERT_TRUE(d.ok()) << sym << ": " << d.status().message();
    for (int k = 0; k < board.num_corners(); ++k) {
      EXPECT_EQ(d->corners[k], truth[k]) << "order " << sym << " corner " << k;
    }
  }
}

TEST(BoardDetector, NoBoardAndNoMarkAreErrors) {
  const Camera cam = TestCamera();
  BoardDetectorOptions opts;
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(90));
  EXPECT_EQ(DetectBoard(blank, opts).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(DetectBoard(cv::Mat(), opts).status().code(), StatusCode::kInvalidArgument);
  // A board without its mark, detected as if it had one: the order would be a guess.
  ChessboardSpec plain;
  plain.has_mark = false;
  RenderOptions ro;
  ro.background = 60;
  const cv::Mat img = RenderBoard(cam, plain, BoardPose(20, 5, 5), ro, nullptr);
  Result<BoardDetection> d = DetectBoard(img, opts);
  EXPECT_EQ(d.status().code(), StatusCode::kDegenerate) << d.status().message();
  // Detected as a plain board it is found, in OpenCV's order.
  BoardDetectorOptions plain_opts;
  plain_opts.board = plain;
  Result<BoardDetection> p = DetectBoard(img, plain_opts);
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_FALSE(p->oriented);
  EXPECT_EQ(p->corners.size(), 49u);
}

// Other boards: OpenCV's 9x6 sample (10x7 squares, no mark) in OpenCV's order.
TEST(BoardDetector, OtherBoardSizes) {
  BoardDetectorOptions opts;
  opts.board.squares_x = 10;
  opts.board.squares_y = 7;
  opts.board.square_mm = 25;
  opts.board.has_mark = false;
  const cv::Mat img =
      cv::imread(std::string(OCELLI_TEST_DATA_DIR) + "/opencv-left-right-chessboard/left01.jpg",
                 cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  Result<BoardDetection> d = DetectBoard(img, opts);
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_EQ(d->corners.size(), 54u);
  // Consecutive corners of a row are one square apart (about 30 px in this image), rows
  // are rows: a sanity check of OpenCV's row-major order.
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c + 1 < 9; ++c) {
      const double step = (d->corners[r * 9 + c + 1] - d->corners[r * 9 + c]).norm();
      EXPECT_GT(step, 15);
      EXPECT_LT(step, 60);
    }
  }
}

}  // namespace
}  // namespace ocelli
