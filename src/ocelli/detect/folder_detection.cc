#include "ocelli/detect/folder_detection.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "ocelli/camera/rig.h"
#include "ocelli/detect/sphere_center.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

bool ParseNonNegative(const std::string& s, int64_t* out) {
  if (s.empty() || s.size() > 15) return false;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *out = v;
  return true;
}

bool IsImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".pgm" || ext == ".tif" || ext == ".tiff" || ext == ".bmp" ||
         ext == ".jpg" || ext == ".jpeg";
}

}  // namespace

std::string FolderDetectionOptions::Validate() const {
  if (in_dir.empty()) return "--in: no input folder given";
  if (out_csv.empty()) return "--out: no output file given";
  if (rig_path.empty() != (sphere_radius_mm <= 0)) {
    return "the sphere-centre correction needs both --rig and --sphere-radius (> 0 mm)";
  }
  if (num_threads < 0) return "num_threads must be >= 0";
  return "";
}

Result<FolderDetectionSummary> DetectFolder(const FolderDetectionOptions& options) {
  if (const std::string err = options.Validate(); !err.empty()) return Status::InvalidArgument(err);
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  if (!fs::is_directory(options.in_dir, ec)) {
    return Status::NotFound(options.in_dir + ": not a folder");
  }
  // Cameras: sub-folders cam<k>, sorted by k.
  std::vector<int64_t> cam_ids;
  for (const auto& entry : fs::directory_iterator(options.in_dir, ec)) {
    if (!entry.is_directory()) continue;
    const std::string name = entry.path().filename().string();
    int64_t k = 0;
    if (name.rfind("cam", 0) == 0 && ParseNonNegative(name.substr(3), &k)) cam_ids.push_back(k);
  }
  if (ec) return Status::IoError(options.in_dir + ": " + ec.message());
  std::sort(cam_ids.begin(), cam_ids.end());
  if (cam_ids.empty()) return Status::NotFound(options.in_dir + ": no cam<k> sub-folders");
  const int n_cams = static_cast<int>(cam_ids.size());

  FolderDetectionSummary summary;
  summary.num_cameras = n_cams;
  // frame number -> image path per camera ("" = none).
  std::map<int64_t, std::vector<std::string>> frames;
  for (int c = 0; c < n_cams; ++c) {
    const fs::path dir = fs::path(options.in_dir) / ("cam" + std::to_string(cam_ids[c]));
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (!entry.is_regular_file() || !IsImageFile(entry.path())) continue;
      int64_t frame = 0;
      if (!ParseNonNegative(entry.path().stem().string(), &frame)) {
        summary.errors.push_back(entry.path().string() + ": file name is not a frame number");
        ++summary.images_failed;
        continue;
      }
      auto& slot = frames[frame];
      slot.resize(n_cams);
      slot[c] = entry.path().string();
    }
  }

  // Optional rig for the expected sizes and the correction.
  std::vector<const Camera*> rig_cams(n_cams, nullptr);
  Rig rig;
  if (!options.rig_path.empty()) {
    Result<Rig> r = ReadRig(options.rig_path);
    if (!r.ok()) return r.status();
    rig = std::move(*r);
    for (int c = 0; c < n_cams; ++c) {
      rig_cams[c] = rig.Find(CameraId(cam_ids[c]));
      if (rig_cams[c] == nullptr) {
        return Status::InvalidArgument(options.rig_path + ": no camera with id " +
                                       std::to_string(cam_ids[c]) + " (folder cam" +
                                       std::to_string(cam_ids[c]) + ")");
      }
    }
  }
  std::vector<cv::Size> expected(n_cams, cv::Size(0, 0));
  for (int c = 0; c < n_cams; ++c) {
    if (rig_cams[c]) expected[c] = cv::Size(rig_cams[c]->width, rig_cams[c]->height);
  }

  std::ofstream out(options.out_csv);
  if (!out) return Status::IoError(options.out_csv + ": cannot open for writing");
  out << "frame,camera,u_px,v_px,radius_px,score\n";

  FrameSetDetector detector(n_cams, options.method, options.blob, options.hough,
                            options.num_threads);
  std::vector<cv::Mat> images(n_cams);
  std::vector<std::vector<Detection>> detections;
  char line[256];
  for (const auto& [frame, paths] : frames) {
    ++summary.num_frames;
    for (int c = 0; c < n_cams; ++c) {
      images[c].release();
      if (paths[c].empty()) continue;
      cv::Mat img = cv::imread(paths[c], cv::IMREAD_UNCHANGED);
      std::string err;
      if (img.empty()) {
        err = "cannot read the image";
      } else if (img.type() != CV_8UC1) {
        err = "not an 8-bit grey image (" + std::to_string(img.channels()) + " channels, depth " +
              std::to_string(img.depth()) + ")";
      } else if (expected[c].area() > 0 && img.size() != expected[c]) {
        std::ostringstream os;
        os << "size " << img.cols << "x" << img.rows << ", expected " << expected[c].width << "x"
           << expected[c].height << (rig_cams[c] ? " (rig)" : " (first image of the camera)");
        err = os.str();
      }
      if (!err.empty()) {
        summary.errors.push_back(paths[c] + ": " + err);
        ++summary.images_failed;
        continue;
      }
      if (expected[c].area() == 0) expected[c] = img.size();
      images[c] = img;
      ++summary.images_read;
    }
    detector.DetectFrameSet(images, &detections);
    for (int c = 0; c < n_cams; ++c) {
      std::vector<Detection>& dets = detections[c];
      if (rig_cams[c] && options.sphere_radius_mm > 0) {
        summary.corrected += CorrectSphereCenters(*rig_cams[c], options.sphere_radius_mm, &dets);
      }
      for (const Detection& d : dets) {
        if (d.clipped) {
          ++summary.clipped;
          continue;
        }
        if (d.merged) {
          ++summary.merged;
          continue;
        }
        std::snprintf(line, sizeof(line), "%lld,%lld,%.4f,%.4f,%.3f,%.3f\n",
                      static_cast<long long>(frame), static_cast<long long>(cam_ids[c]),
                      d.uv_px.x(), d.uv_px.y(), d.radius_px, d.score);
        out << line;
        ++summary.detections;
      }
    }
  }
  out.flush();
  if (!out) return Status::IoError(options.out_csv + ": write failed");
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace ocelli
