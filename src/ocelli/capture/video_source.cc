#include "ocelli/capture/video_source.h"

#include <algorithm>
#include <filesystem>
#include <regex>

#include "ocelli/capture/recorded_frames.h"

namespace ocelli {

namespace fs = std::filesystem;

Result<std::unique_ptr<VideoSource>> VideoSource::Open(const std::string& dir,
                                                       const VideoSourceOptions& options) {
  if (!fs::is_directory(dir)) return Status::NotFound(dir + ": no such folder");
  if (options.fps < 0) return Status::InvalidArgument("video source: fps must be positive");
  std::unique_ptr<VideoSource> src(new VideoSource());
  src->dir_ = dir;
  const std::regex name_re("cam([0-9]+)\\.(avi|mp4|mkv|mov|mjpg|mjpeg)", std::regex::icase);
  std::vector<std::pair<CameraId, std::string>> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || !std::regex_match(name, m, name_re)) continue;
    const CameraId id(std::stoll(m[1]));
    if (!options.cameras.empty() &&
        std::find(options.cameras.begin(), options.cameras.end(), id) == options.cameras.end()) {
      continue;
    }
    for (const auto& [other, path] : found) {
      if (other == id) {
        return Status::InvalidArgument(dir + ": two videos for camera " + std::to_string(id.value) +
                                       " (" + fs::path(path).filename().string() + ", " + name +
                                       ")");
      }
    }
    found.emplace_back(id, entry.path().string());
  }
  if (found.empty()) return Status::NotFound(dir + ": no cam<k>.avi / .mp4 / .mkv videos found");
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  double file_fps = 0;
  src->num_frames_ = -1;
  for (const auto& [id, path] : found) {
    Video v;
    v.id = id;
    v.path = path;
    if (!v.capture.open(path) || !v.capture.isOpened()) {
      return Status::InvalidArgument(path + ": not a video OpenCV can read");
    }
    const double n = v.capture.get(cv::CAP_PROP_FRAME_COUNT);
    const int64_t frames = n > 0 ? static_cast<int64_t>(n) : 0;
    if (frames == 0) return Status::InvalidArgument(path + ": the video has no frames");
    src->num_frames_ = src->num_frames_ < 0 ? frames : std::min(src->num_frames_, frames);
    if (file_fps == 0) file_fps = v.capture.get(cv::CAP_PROP_FPS);
    src->cameras_.push_back(id);
    src->videos_.push_back(std::move(v));
  }
  src->fps_ = options.fps > 0 ? options.fps : (file_fps > 0 ? file_fps : 30.0);
  auto times = ReadFrameTimes(dir);
  if (!times.ok()) return times.status();
  src->time_of_frame_ = std::move(*times);
  return src;
}

std::vector<CapturedFrame> VideoSource::Capture(int64_t sequence) {
  std::vector<CapturedFrame> out;
  out.reserve(videos_.size());
  const auto t = time_of_frame_.find(sequence);
  const double time_s = t != time_of_frame_.end() ? t->second : sequence / fps_;
  for (Video& v : videos_) {
    CapturedFrame f;
    f.camera_id = v.id;
    f.sequence = sequence;
    f.time_s = time_s;
    f.timestamp_ns = static_cast<int64_t>(time_s * 1e9);
    if (sequence < 0 || sequence >= num_frames_) {
      f.status = Status::NotFound(v.path + ": no frame " + std::to_string(sequence) +
                                  " (the video has " + std::to_string(num_frames_) + ")");
      out.push_back(std::move(f));
      continue;
    }
    if (sequence != v.next_frame) {
      v.capture.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(sequence));
    }
    cv::Mat img;
    const bool ok = v.capture.read(img) && !img.empty();
    v.next_frame = sequence + 1;
    if (!ok) {
      f.status =
          Status::InvalidArgument(v.path + ": frame " + std::to_string(sequence) + " unreadable");
    } else if (f.status = ToGrey8(&img, v.path); f.status.ok()) {
      f.image = img;
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace ocelli
