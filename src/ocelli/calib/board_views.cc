#include "ocelli/calib/board_views.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "ocelli/io/frame_folder.h"
#include "ocelli/util/limits.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

// Reads an image as 8-bit grey and checks it against the camera's size so far (0: the
// first image sets it).
Result<cv::Mat> ReadBoardImage(const std::string& file, int* width, int* height) {
  cv::Mat img;
  try {
    img = cv::imread(file, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    // A header claiming more pixels than OpenCV decodes (65535 x 65535) throws.
    return Status::InvalidArgument(file + ": not a readable image (" + e.err + ")");
  }
  if (img.empty()) return Status::InvalidArgument(file + ": not a readable image");
  if (img.cols > kMaxImageSide || img.rows > kMaxImageSide)
    return Status::InvalidArgument(file + ": image larger than " + std::to_string(kMaxImageSide) +
                                   " px a side");
  if (*width == 0) {
    *width = img.cols;
    *height = img.rows;
  } else if (img.cols != *width || img.rows != *height) {
    return Status::InvalidArgument(file + ": " + std::to_string(img.cols) + "x" +
                                   std::to_string(img.rows) + ", the camera's other images are " +
                                   std::to_string(*width) + "x" + std::to_string(*height));
  }
  return img;
}

}  // namespace

Result<ChessboardSpec> BoardFromInnerCorners(int cols, int rows, double square_mm, bool no_mark) {
  if (cols < 2 || rows < 2) {
    return Status::InvalidArgument("board: at least 2x2 inner corners, got " +
                                   std::to_string(cols) + "x" + std::to_string(rows));
  }
  if (!(square_mm > 0) || !std::isfinite(square_mm)) {
    return Status::InvalidArgument("board: the square size must be a positive number of mm");
  }
  ChessboardSpec b;
  b.squares_x = cols + 1;
  b.squares_y = rows + 1;
  b.square_mm = square_mm;
  b.mark_radius_mm = 0.3 * square_mm;
  b.has_mark = !no_mark && cols == 7 && rows == 7;
  return b;
}

Result<BoardViews> DetectBoardViews(const std::vector<std::string>& files,
                                    const BoardDetectorOptions& options) {
  BoardViews out;
  for (const std::string& file : files) {
    Result<cv::Mat> img = ReadBoardImage(file, &out.width, &out.height);
    if (!img.ok()) return img.status();
    Result<BoardDetection> d = DetectBoard(*img, options);
    if (!d.ok()) {
      out.skipped.push_back(file + ": " + d.status().message());
      continue;
    }
    ViewCorrespondences v;
    v.view = static_cast<int>(out.views.size());
    v.name = fs::path(file).filename().string();
    v.points = options.board.CornersInBoard();
    v.pixels = d->corners;
    out.views.push_back(std::move(v));
  }
  return out;
}

Result<RigBoardViews> DetectRigBoardViews(const std::string& frame_folder,
                                          const BoardDetectorOptions& options) {
  Result<FrameFolderIndex> index = IndexFrameFolder(frame_folder);
  if (!index.ok()) return index.status();
  RigBoardViews out;
  out.skipped = index->problems;
  for (int64_t k : index->cameras) {
    RigCameraInput cam{CameraId(k), 0, 0};
    const int camera_index = static_cast<int>(out.cameras.size());
    for (const auto& [frame, by_camera] : index->images) {
      const auto it = by_camera.find(k);
      if (it == by_camera.end()) continue;
      Result<cv::Mat> img = ReadBoardImage(it->second, &cam.width, &cam.height);
      if (!img.ok()) return img.status();
      Result<BoardDetection> d = DetectBoard(*img, options);
      if (!d.ok()) {
        out.skipped.push_back(it->second + ": " + d.status().message());
        continue;
      }
      out.observations.push_back(
          {camera_index, static_cast<int>(frame),
           CameraFolderName(k) + "/" + fs::path(it->second).filename().string(), d->corners});
    }
    out.cameras.push_back(cam);
  }
  return out;
}

}  // namespace ocelli
