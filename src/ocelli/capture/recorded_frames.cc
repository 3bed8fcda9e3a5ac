#include "ocelli/capture/recorded_frames.h"

#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "ocelli/io/csv_tables.h"

namespace ocelli {

Result<std::map<int64_t, double>> ReadFrameTimes(const std::string& dir) {
  std::map<int64_t, double> times;
  const std::string truth = (std::filesystem::path(dir) / "truth.csv").string();
  if (!std::filesystem::exists(truth)) return times;
  auto rows = ReadTruthCsv(truth);
  if (!rows.ok()) return rows.status();
  for (const TruthRow& r : *rows) times[r.frame] = r.time_s;
  return times;
}

Status ToGrey8(cv::Mat* image, const std::string& what) {
  cv::Mat img = *image;
  if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 256);
  if (img.type() != CV_8UC1) return Status::InvalidArgument(what + ": unsupported pixel format");
  *image = img;
  return Status::Ok();
}

}  // namespace ocelli
