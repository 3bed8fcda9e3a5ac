#include "ocelli/capture/dir_source.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>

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
  const std::regex cam_re("cam([0-9]+)"), frame_re("([0-9]+)\\.(png|pgm|tif|tiff|bmp|jpg)");
  int64_t max_frame = -1;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || !std::regex_match(name, m, cam_re)) continue;
    const CameraId id(std::stoll(m[1]));
    if (!options.cameras.empty() &&
        std::find(options.cameras.begin(), options.cameras.end(), id) == options.cameras.end()) {
      continue;
    }
    bool any = false;
    for (const auto& f : fs::directory_iterator(entry.path())) {
      std::smatch fm;
      const std::string fname = f.path().filename().string();
      if (std::regex_match(fname, fm, frame_re)) {
        any = true;
        max_frame = std::max<int64_t>(max_frame, std::stoll(fm[1]));
      }
    }
    if (any) src->cameras_.push_back(id);
  }
  if (src->cameras_.empty()) {
    return Status::NotFound(dir + ": no cam<k>/<frame>.png images found");
  }
  std::sort(src->cameras_.begin(), src->cameras_.end());
  src->num_frames_ = max_frame + 1;
  auto times = ReadFrameTimes(dir);
  if (!times.ok()) return times.status();
  src->time_of_frame_ = std::move(*times);
  return src;
}

std::vector<CapturedFrame> DirSource::Capture(int64_t sequence) {
  std::vector<CapturedFrame> out;
  out.reserve(cameras_.size());
  char name[32];
  std::snprintf(name, sizeof(name), "%06lld.png", static_cast<long long>(sequence));
  const auto t = time_of_frame_.find(sequence);
  const double time_s = t != time_of_frame_.end() ? t->second : sequence / options_.fps;
  for (CameraId id : cameras_) {
    CapturedFrame f;
    f.camera_id = id;
    f.sequence = sequence;
    f.time_s = time_s;
    f.timestamp_ns = static_cast<int64_t>(time_s * 1e9);
    const std::string path = (fs::path(dir_) / ("cam" + std::to_string(id.value)) / name).string();
    if (!fs::exists(path)) {
      f.status = Status::NotFound(path + ": missing frame");
    } else {
      cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
      if (img.empty()) {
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
