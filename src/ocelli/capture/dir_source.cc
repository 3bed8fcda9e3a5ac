#include "ocelli/capture/dir_source.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "ocelli/capture/recorded_frames.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;

Result<std::unique_ptr<DirSource>> DirSource::Open(const std::string& dir,
                                                   const DirSourceOptions& options) {
  if (!fs::is_directory(dir)) return Status::NotFound(dir + ": no such folder");
  if (!(options.fps > 0)) return Status::InvalidArgument("dir source: fps must be positive");
  std::unique_ptr<DirSource> src(new DirSource());
  src->dir_ = dir;
  src->options_ = options;
  FrameFolderOptions fo;
  for (CameraId id : options.cameras) fo.cameras.push_back(id.value);
  Result<FrameFolderIndex> index = IndexFrameFolder(dir, fo);
  if (!index.ok()) return index.status();
  src->index_ = std::move(*index);
  for (int64_t k : src->index_.cameras) src->cameras_.push_back(CameraId(k));
  src->num_frames_ = src->index_.num_frames();
  auto times = ReadFrameTimes(dir);
  if (!times.ok()) return times.status();
  src->time_of_frame_ = std::move(*times);
  return src;
}

std::vector<CapturedFrame> DirSource::Capture(int64_t sequence) {
  std::vector<CapturedFrame> out;
  out.reserve(cameras_.size());
  const auto t = time_of_frame_.find(sequence);
  const double time_s = t != time_of_frame_.end() ? t->second : sequence / options_.fps;
  for (CameraId id : cameras_) {
    CapturedFrame f;
    f.camera_id = id;
    f.sequence = sequence;
    f.time_s = time_s;
    f.timestamp_ns = static_cast<int64_t>(time_s * 1e9);
    const std::string path = index_.Find(id.value, sequence);
    if (path.empty()) {
      f.status = Status::NotFound(FrameImagePath(dir_, id.value, sequence) + ": missing frame");
    } else {
      cv::Mat img;
      try {
        img = cv::imread(path, cv::IMREAD_UNCHANGED);
      } catch (const cv::Exception& e) {
        // A header claiming more pixels than OpenCV decodes (65535 x 65535) throws.
        f.status = Status::InvalidArgument(path + ": not a readable image (" + e.err + ")");
      }
      if (!f.status.ok()) {
        // said above
      } else if (img.empty()) {
        f.status = Status::InvalidArgument(path + ": not a readable image");
      } else if (f.status = ToGrey8(&img, path); f.status.ok()) {
        f.image = img;
      }
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace ocelli
