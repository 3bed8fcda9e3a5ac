#include "ocelli/pipeline/tracker.h"

#include <algorithm>
#include <future>

#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

std::string TrackerOptions::Validate() const {
  if (std::string e = camera.Validate(); !e.empty()) return "camera: " + e;
  if (std::string e = main.Validate(); !e.empty()) return "main: " + e;
  if (camera_threads < 1) return "camera_threads must be >= 1";
  return "";
}

Tracker::Tracker(const Rig& rig, const TrackerOptions& options)
    : rig_(rig), options_(options), main_stage_(rig, options.main) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "TrackerOptions: " << e);
  for (const Camera& cam : rig_.cameras) camera_stages_.emplace_back(cam, options.camera);
  frame_set_.cameras.reserve(rig_.cameras.size());
}

Tracker::~Tracker() = default;

std::vector<Marker3d> Tracker::ProcessFrames(const std::vector<CapturedFrame>& frames,
                                             int64_t sequence, double time_s) {
  Stopwatch watch;
  frame_set_.sequence = sequence;
  frame_set_.time_s = time_s;
  frame_set_.cameras.clear();
  // Frames in rig order; a camera without a good frame is simply absent (not visible).
  std::vector<std::pair<int, const CapturedFrame*>> work;
  for (const CapturedFrame& f : frames) {
    if (!f.status.ok() || f.image.empty()) continue;
    const int i = rig_.IndexOf(f.camera_id);
    if (i < 0) continue;
    work.emplace_back(i, &f);
  }
  std::sort(work.begin(), work.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  if (options_.camera_threads > 1 && work.size() > 1) {
    std::vector<std::future<CameraObservations>> futures;
    for (const auto& [i, f] : work) {
      futures.push_back(std::async(std::launch::async, [this, i = i, f = f, sequence, time_s] {
        return camera_stages_[i].Process(f->image, sequence, time_s, f->timestamp_ns);
      }));
    }
    for (auto& fut : futures) frame_set_.cameras.push_back(fut.get());
  } else {
    for (const auto& [i, f] : work) {
      frame_set_.cameras.push_back(
          camera_stages_[i].Process(f->image, sequence, time_s, f->timestamp_ns));
    }
  }
  last_times_.camera_s = watch.ElapsedSeconds();
  watch.Restart();
  std::vector<Marker3d> markers = main_stage_.Process(frame_set_);
  last_times_.main_s = watch.ElapsedSeconds();
  return markers;
}

std::vector<Marker3d> Tracker::ProcessDetections(
    const std::vector<std::pair<CameraId, std::vector<Detection>>>& detections, int64_t sequence,
    double time_s) {
  Stopwatch watch;
  frame_set_.sequence = sequence;
  frame_set_.time_s = time_s;
  frame_set_.cameras.clear();
  std::vector<std::pair<int, const std::vector<Detection>*>> work;
  for (const auto& [id, dets] : detections) {
    const int i = rig_.IndexOf(id);
    if (i >= 0) work.emplace_back(i, &dets);
  }
  std::sort(work.begin(), work.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  const int64_t ts = static_cast<int64_t>(time_s * 1e9);
  for (const auto& [i, dets] : work) {
    frame_set_.cameras.push_back(camera_stages_[i].ProcessDetections(*dets, sequence, time_s, ts));
  }
  last_times_.camera_s = watch.ElapsedSeconds();
  watch.Restart();
  std::vector<Marker3d> markers = main_stage_.Process(frame_set_);
  last_times_.main_s = watch.ElapsedSeconds();
  return markers;
}

}  // namespace ocelli
