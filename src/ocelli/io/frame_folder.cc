#include "ocelli/io/frame_folder.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

namespace ocelli {

namespace fs = std::filesystem;

namespace {

// A non-negative decimal number of at most 15 digits (so it cannot overflow).
bool ParseFrameNumber(const std::string& s, int64_t* out) {
  if (s.empty() || s.size() > 15) return false;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

}  // namespace

std::string CameraFolderName(int64_t camera) { return "cam" + std::to_string(camera); }

std::string FrameImagePath(const std::string& dir, int64_t camera, int64_t frame,
                           const std::string& ext) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06lld.", static_cast<long long>(frame));
  return (fs::path(dir) / CameraFolderName(camera) / (name + ext)).string();
}

bool IsFrameImageExtension(const std::string& extension) {
  std::string e = extension;
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ".png" || e == ".pgm" || e == ".tif" || e == ".tiff" || e == ".bmp" || e == ".jpg" ||
         e == ".jpeg";
}

std::string FrameFolderIndex::Find(int64_t camera, int64_t frame) const {
  const auto f = images.find(frame);
  if (f == images.end()) return "";
  const auto c = f->second.find(camera);
  return c == f->second.end() ? "" : c->second;
}

Result<FrameFolderIndex> IndexFrameFolder(const std::string& dir,
                                          const FrameFolderOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::NotFound(dir + ": not a folder");
  FrameFolderIndex index;
  index.dir = dir;
  std::vector<std::pair<int64_t, fs::path>> camera_dirs;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    int64_t k = 0;
    if (!entry.is_directory() || name.rfind("cam", 0) != 0 ||
        !ParseFrameNumber(name.substr(3), &k)) {
      continue;
    }
    if (!options.cameras.empty() &&
        std::find(options.cameras.begin(), options.cameras.end(), k) == options.cameras.end()) {
      continue;
    }
    camera_dirs.emplace_back(k, entry.path());
  }
  if (ec) return Status::IoError(dir + ": " + ec.message());
  std::sort(camera_dirs.begin(), camera_dirs.end());
  for (const auto& [k, path] : camera_dirs) {
    bool any = false;
    for (const auto& f : fs::directory_iterator(path, ec)) {
      if (!f.is_regular_file() || !IsFrameImageExtension(f.path().extension().string())) continue;
      int64_t frame = 0;
      if (!ParseFrameNumber(f.path().stem().string(), &frame)) {
        index.problems.push_back(f.path().string() + ": file name is not a frame number");
        continue;
      }
      if (frame > options.max_frame) {
        return Status::InvalidArgument(f.path().string() + ": frame number above " +
                                       std::to_string(options.max_frame));
      }
      auto [it, inserted] = index.images[frame].emplace(k, f.path().string());
      if (!inserted) {
        // Keep one, deterministically: the lexicographically first name.
        index.problems.push_back(f.path().string() + ": frame " + std::to_string(frame) +
                                 " of camera " + std::to_string(k) + " given twice (also " +
                                 it->second + ")");
        it->second = std::min(it->second, f.path().string());
      }
      any = true;
    }
    if (ec) return Status::IoError(path.string() + ": " + ec.message());
    if (any) index.cameras.push_back(k);
  }
  if (index.cameras.empty()) {
    return Status::NotFound(dir + ": no cam<k>/<frame>.<png|jpg|...> images");
  }
  return index;
}

}  // namespace ocelli
