// Detects the cameras of one frame set in parallel: one detector object per camera
// (detectors hold per-frame buffers and are not thread-safe), a small pool of threads
// started once and reused for every frame set (no thread creation on the hot path).
#pragma once

#include <atomic>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string_view>
#include <thread>
#include <vector>

#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/hough_detector.h"
#include "ocelli/detect/sphere_detector.h"
#include "ocelli/scene/detection.h"

namespace ocelli {

enum class DetectMethod {
  kFast,   // BlobDetector
  kHough,  // HoughDetector (the papers' CHT)
};
std::string_view DetectMethodName(DetectMethod m);
bool DetectMethodFromName(std::string_view name, DetectMethod* m);

std::unique_ptr<SphereDetector> MakeSphereDetector(DetectMethod method,
                                                   const BlobDetectorOptions& blob = {},
                                                   const HoughDetectorOptions& hough = {});

class FrameSetDetector {
 public:
  // One detector per camera (index k = camera k of the frame set). num_threads: total
  // threads working on a frame set, the caller's included; 0 = min(cameras, cores).
  explicit FrameSetDetector(std::vector<std::unique_ptr<SphereDetector>> detectors,
                            int num_threads = 0);
  // num_cameras detectors of the same method and options.
  FrameSetDetector(int num_cameras, DetectMethod method, const BlobDetectorOptions& blob = {},
                   const HoughDetectorOptions& hough = {}, int num_threads = 0);
  ~FrameSetDetector();
  FrameSetDetector(const FrameSetDetector&) = delete;
  FrameSetDetector& operator=(const FrameSetDetector&) = delete;

  int num_cameras() const { return static_cast<int>(detectors_.size()); }
  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }
  SphereDetector& detector(int camera_index) { return *detectors_.at(camera_index); }

  // images.size() == num_cameras(); an empty Mat means "no image from this camera"
  // and gives no detections. (*detections)[k] receives camera k's detections (the outer
  // vector is resized; inner vectors keep their capacity). Blocks until all are done;
  // an exception in a worker (a CheckError) is rethrown here.
  void DetectFrameSet(const std::vector<cv::Mat>& images,
                      std::vector<std::vector<Detection>>* detections);

 private:
  void WorkerLoop();
  void RunTasks();

  std::vector<std::unique_ptr<SphereDetector>> detectors_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  bool stop_ = false;
  int busy_workers_ = 0;
  std::atomic<int> next_task_{0};
  const std::vector<cv::Mat>* images_ = nullptr;
  std::vector<std::vector<Detection>>* out_ = nullptr;
  std::exception_ptr error_;
};

}  // namespace ocelli
