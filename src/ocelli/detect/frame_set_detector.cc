#include "ocelli/detect/frame_set_detector.h"

#include <algorithm>

#include "ocelli/util/check.h"

namespace ocelli {

std::string_view DetectMethodName(DetectMethod m) {
  return m == DetectMethod::kFast ? "fast" : "hough";
}

bool DetectMethodFromName(std::string_view name, DetectMethod* m) {
  if (name == "fast") {
    *m = DetectMethod::kFast;
  } else if (name == "hough") {
    *m = DetectMethod::kHough;
  } else {
    return false;
  }
  return true;
}

std::unique_ptr<SphereDetector> MakeSphereDetector(DetectMethod method,
                                                   const BlobDetectorOptions& blob,
                                                   const HoughDetectorOptions& hough) {
  if (method == DetectMethod::kHough) return std::make_unique<HoughDetector>(hough);
  return std::make_unique<BlobDetector>(blob);
}

namespace {
std::vector<std::unique_ptr<SphereDetector>> MakeMany(int n, DetectMethod method,
                                                      const BlobDetectorOptions& blob,
                                                      const HoughDetectorOptions& hough) {
  OCELLI_CHECK_GE(n, 0);
  std::vector<std::unique_ptr<SphereDetector>> out;
  for (int i = 0; i < n; ++i) out.push_back(MakeSphereDetector(method, blob, hough));
  return out;
}
}  // namespace

FrameSetDetector::FrameSetDetector(int num_cameras, DetectMethod method,
                                   const BlobDetectorOptions& blob,
                                   const HoughDetectorOptions& hough, int num_threads)
    : FrameSetDetector(MakeMany(num_cameras, method, blob, hough), num_threads) {}

FrameSetDetector::FrameSetDetector(std::vector<std::unique_ptr<SphereDetector>> detectors,
                                   int num_threads)
    : detectors_(std::move(detectors)) {
  for (const auto& d : detectors_) OCELLI_CHECK(d != nullptr);
  OCELLI_CHECK_GE(num_threads, 0);
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  int threads = num_threads > 0 ? num_threads : std::min(num_cameras(), cores);
  threads = std::clamp(threads, 1, std::max(1, num_cameras()));
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { WorkerLoop(); });
}

FrameSetDetector::~FrameSetDetector() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void FrameSetDetector::RunTasks() {
  for (;;) {
    const int k = next_task_.fetch_add(1);
    if (k >= num_cameras()) return;
    try {
      const cv::Mat& img = (*images_)[k];
      if (img.empty()) {
        (*out_)[k].clear();
      } else {
        detectors_[k]->Detect(img, &(*out_)[k]);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }
}

void FrameSetDetector::WorkerLoop() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    RunTasks();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --busy_workers_;
    }
    done_cv_.notify_one();
  }
}

void FrameSetDetector::DetectFrameSet(const std::vector<cv::Mat>& images,
                                      std::vector<std::vector<Detection>>* detections) {
  OCELLI_CHECK_MSG(static_cast<int>(images.size()) == num_cameras(),
                   images.size() << " images for " << num_cameras() << " cameras");
  OCELLI_CHECK(detections != nullptr);
  detections->resize(num_cameras());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    images_ = &images;
    out_ = detections;
    error_ = nullptr;
    next_task_.store(0);
    busy_workers_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_cv_.notify_all();
  RunTasks();
  std::exception_ptr error;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    done_cv_.wait(lock, [&] { return busy_workers_ == 0; });
    images_ = nullptr;
    out_ = nullptr;
    error = error_;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace ocelli
