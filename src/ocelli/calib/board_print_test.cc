// The printable board, checked as a user would check a print: the PNG at a known
// resolution goes through the board detector, which must find all 49 corners in the
// documented order (corner 0 at the mark's lower left, x to the right, y up: the board
// frame seen from its printed face) at the true scale; PDF and SVG pages have the paper's
// size; bad requests are refused and leave no file.
#include "ocelli/calib/board_print.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "ocelli/calib/board_detector.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

std::string Dir() {
  const fs::path d = fs::path(::testing::TempDir()) / ("board_print_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d.string();
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(BoardPrint, PngAtKnownResolutionIsDetectedInOrderAtTrueScale) {
  const ChessboardSpec board;  // the papers': 8 x 8 x 20 mm, mark in square (0, 0)
  BoardPrintOptions o;
  o.png_dpi = 150;
  const std::string path = Dir() + "/board.png";
  ASSERT_TRUE(WriteBoardPrint(board, path, o).ok());
  const cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  const double px_per_mm = o.png_dpi / 25.4;
  EXPECT_EQ(img.cols, std::lround(210 * px_per_mm));  // A4 portrait: the board is square
  EXPECT_EQ(img.rows, std::lround(297 * px_per_mm));
  BoardDetectorOptions d;
  d.board = board;
  Result<BoardDetection> det = DetectBoard(img, d);
  ASSERT_TRUE(det.ok()) << det.status().message();
  ASSERT_EQ(det->corners.size(), 49u);
  // Where the page puts inner corner (i, j): centred on A4, the board's outer square
  // is 200 mm; corner (0, 0) lies one margin and one square in from the lower left, and
  // board y runs up the page. Pixel centres sit at half-integers of the page's pixels.
  const double left = (210 - 200) / 2.0, top = (297 - 200) / 2.0;
  const double x00 = left + board.margin_mm + board.square_mm;
  const double y00 = top + 200 - board.margin_mm - board.square_mm;
  double worst = 0;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j) {
      const Eigen::Vector2d want((x00 + j * board.square_mm) * px_per_mm - 0.5,
                                 (y00 - i * board.square_mm) * px_per_mm - 0.5);
      worst = std::max(worst, (det->corners[i * 7 + j] - want).norm());
    }
  }
  std::printf("worst corner off its true place: %.3f px (a square is %.1f px)\n", worst,
              board.square_mm * px_per_mm);
  // Anti-aliased edges of an ideal print: the detector's own sub-pixel accuracy on
  // sharp boards is ~0.01 px; a wrong scale (0.1 %) would move the far corners 0.1 px,
  // a wrong order or a mirror whole squares.
  EXPECT_LT(worst, 0.05);
}

TEST(BoardPrint, PdfAndSvgHaveThePapersSizeAndAFitPageHugsTheBoard) {
  const ChessboardSpec board;
  const std::string dir = Dir();
  ASSERT_TRUE(WriteBoardPrint(board, dir + "/board.pdf").ok());
  const std::string pdf = Slurp(dir + "/board.pdf");
  EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u);
  EXPECT_NE(pdf.find("/MediaBox [ 0 0 595.275591 841.889764 ]"), std::string::npos)
      << "A4 in points";
  ASSERT_TRUE(WriteBoardPrint(board, dir + "/board.svg").ok());
  const std::string svg = Slurp(dir + "/board.svg");
  EXPECT_NE(svg.find("width=\"210mm\""), std::string::npos);
  EXPECT_NE(svg.find("height=\"297mm\""), std::string::npos);
  BoardPrintOptions fit;
  fit.page = "fit";
  fit.caption_mm = 0;
  fit.png_dpi = 25.4;  // 1 px per mm
  ASSERT_TRUE(WriteBoardPrint(board, dir + "/fit.png", fit).ok());
  const cv::Mat img = cv::imread(dir + "/fit.png", cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(img.cols, 200);
  EXPECT_EQ(img.rows, 200);
}

TEST(BoardPrint, BadRequestsAreRefusedAndLeaveNoFile) {
  const std::string dir = Dir();
  ChessboardSpec big;
  big.square_mm = 40;  // 8 x 40 + 40 = 360 mm: not on A4
  EXPECT_EQ(WriteBoardPrint(big, dir + "/big.pdf").code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(fs::exists(dir + "/big.pdf"));
  BoardPrintOptions fit;
  fit.page = "fit";
  EXPECT_TRUE(WriteBoardPrint(big, dir + "/big.pdf", fit).ok());
  EXPECT_EQ(WriteBoardPrint(ChessboardSpec(), dir + "/board.xyz").code(),
            StatusCode::kInvalidArgument);
  BoardPrintOptions a5;
  a5.page = "a5";
  EXPECT_EQ(WriteBoardPrint(ChessboardSpec(), dir + "/a5.pdf", a5).code(),
            StatusCode::kInvalidArgument);
  ChessboardSpec fat;
  fat.mark_radius_mm = 15;  // wider than its square
  EXPECT_EQ(WriteBoardPrint(fat, dir + "/fat.pdf").code(), StatusCode::kInvalidArgument);
  const Status s = WriteBoardPrint(ChessboardSpec(), dir + "/no/such/folder/board.pdf");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no/such/folder/board.pdf"), std::string::npos) << s.message();
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  }
}

}  // namespace
}  // namespace ocelli
