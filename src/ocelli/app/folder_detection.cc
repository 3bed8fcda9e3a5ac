#include "ocelli/app/folder_detection.h"

#include <unistd.h>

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
#include "ocelli/io/frame_folder.h"
#include "ocelli/util/atomic_file.h"
#include "ocelli/util/limits.h"

namespace ocelli {

namespace fs = std::filesystem;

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
  Result<FrameFolderIndex> index = IndexFrameFolder(options.in_dir);
  if (!index.ok()) return index.status();
  const std::vector<int64_t>& cam_ids = index->cameras;
  const int n_cams = static_cast<int>(cam_ids.size());

  FolderDetectionSummary summary;
  summary.num_cameras = n_cams;
  for (const std::string& p : index->problems) {
    summary.errors.push_back(p);
    ++summary.images_failed;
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

  // Collected, then written atomically with every write checked: a full disk leaves no
  // partial table. The folder is checked writable before the images are read.
  const std::string out_dir = fs::path(options.out_csv).parent_path().string();
  if (::access(out_dir.empty() ? "." : out_dir.c_str(), W_OK) != 0)
    return Status::IoError(options.out_csv + ": its folder is missing or not writable");
  std::string out = "frame,camera,u_px,v_px,radius_px,score\n";

  FrameSetDetector detector(n_cams, options.method, options.blob, options.hough,
                            options.num_threads);
  std::vector<cv::Mat> images(n_cams);
  std::vector<std::vector<Detection>> detections;
  char line[256];
  std::vector<std::string> paths(n_cams);
  for (const auto& [frame, by_camera] : index->images) {
    ++summary.num_frames;
    for (int c = 0; c < n_cams; ++c) {
      images[c].release();
      const auto it = by_camera.find(cam_ids[c]);
      paths[c] = it == by_camera.end() ? "" : it->second;
      if (paths[c].empty()) continue;
      cv::Mat img;
      std::string err;
      try {
        img = cv::imread(paths[c], cv::IMREAD_UNCHANGED);
      } catch (const cv::Exception& e) {
        // A header claiming more pixels than OpenCV decodes (65535 x 65535) throws.
        err = "cannot read the image (" + e.err + ")";
      }
      if (!err.empty()) {
        // said above
      } else if (img.empty()) {
        err = "cannot read the image";
      } else if (img.cols > kMaxImageSide || img.rows > kMaxImageSide) {
        err = "larger than " + std::to_string(kMaxImageSide) + " px a side";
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
        out += line;
        ++summary.detections;
      }
    }
  }
  // Nothing read is no result: an empty table with exit 0 would pass for "no spheres".
  if (summary.images_read == 0 && summary.images_failed > 0) {
    return Status::InvalidArgument(options.in_dir + ": none of the " +
                                   std::to_string(summary.images_failed) +
                                   " images could be used (first: " + summary.errors.front() + ")");
  }
  if (Status s = WriteTextFileAtomically(options.out_csv, out); !s.ok()) return s;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace ocelli
