#include "ocelli/pipeline/tracker.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

std::string TrackerOptions::Validate() const {
  if (std::string e = camera.Validate(); !e.empty()) return "camera: " + e;
  if (std::string e = main.Validate(); !e.empty()) return "main: " + e;
  if (camera_threads < 1) return "camera_threads must be >= 1";
  return "";
}

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Threads that stay for the tracker's life and share each frame set's cameras. Cameras
// are claimed one at a time from a shared counter, the calling thread included: a worker
// that is slow to wake (a loaded machine) leaves its share to the caller instead of
// holding the frame set up, so two threads are never slower than one. Starting a thread
// per camera per frame set costs more than the camera's work.
class Tracker::CameraWorkers {
 public:
  explicit CameraWorkers(int threads) {
    for (int t = 1; t < threads; ++t) threads_.emplace_back([this] { Loop(); });
  }
  ~CameraWorkers() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      ++generation_;
      generation_seen_.store(generation_, std::memory_order_release);
    }
    start_.notify_all();
    for (std::thread& t : threads_) t.join();
  }
  void Run(size_t items, const std::function<void(size_t)>& job) {
    uint64_t generation = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &job;
      items_ = items;
      generation = ++generation_;
      done_.store(0, std::memory_order_relaxed);
      // The claim counter carries the generation, so a worker that read an older frame
      // set's job can never claim an item of this one.
      claim_.store(generation << 32, std::memory_order_release);
      generation_seen_.store(generation_, std::memory_order_release);
    }
    start_.notify_all();
    Work(generation, items, job);
    // What is left is being processed by a worker that claimed it.
    for (int spin = 0; spin < 20000 && done_.load(std::memory_order_acquire) != items; ++spin) {
      CpuRelax();
    }
    std::unique_lock<std::mutex> lock(mutex_);
    finished_.wait(lock, [&] { return done_.load(std::memory_order_acquire) == items; });
  }

 private:
  // Claims and runs items of `generation` until none is left.
  void Work(uint64_t generation, size_t items, const std::function<void(size_t)>& job) {
    while (true) {
      uint64_t c = claim_.load(std::memory_order_acquire);
      size_t k = 0;
      do {
        if ((c >> 32) != generation) return;
        k = static_cast<size_t>(c & 0xffffffffu);
        if (k >= items) return;
      } while (!claim_.compare_exchange_weak(c, c + 1, std::memory_order_acq_rel));
      job(k);
      if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == items) {
        std::lock_guard<std::mutex> lock(mutex_);  // the caller may be about to wait
        finished_.notify_one();
      }
    }
  }

  void Loop() {
    uint64_t seen = 0;
    while (true) {
      const std::function<void(size_t)>* job = nullptr;
      size_t items = 0;
      // Frame sets come back to back while tracking: a short spin catches the next one
      // without the sleep and wake-up (tens of microseconds each) a condition variable
      // costs; a quiet tracker still ends up asleep.
      for (int spin = 0; spin < 20000 && generation_seen_.load(std::memory_order_acquire) == seen;
           ++spin) {
        CpuRelax();
      }
      {
        std::unique_lock<std::mutex> lock(mutex_);
        start_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
        if (stop_) return;
        job = job_;
        items = items_;
      }
      Work(seen, items, *job);
    }
  }

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_, finished_;
  const std::function<void(size_t)>* job_ = nullptr;
  size_t items_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
  std::atomic<uint64_t> generation_seen_{0};  // generation_, for the spinning waits
  std::atomic<uint64_t> claim_{0};            // generation << 32 | next item
  std::atomic<size_t> done_{0};               // items of this generation finished
};

Tracker::Tracker(const Rig& rig, const TrackerOptions& options)
    : rig_(rig), options_(options), main_stage_(rig, options.main) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "TrackerOptions: " << e);
  for (const Camera& cam : rig_.cameras) camera_stages_.emplace_back(cam, options.camera);
  frame_set_.cameras.reserve(rig_.cameras.size());
  if (options.camera_threads > 1 && rig_.cameras.size() > 1) {
    workers_ = std::make_unique<CameraWorkers>(
        std::min<int>(options.camera_threads, static_cast<int>(rig_.cameras.size())));
  }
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
  if (workers_ && work.size() > 1) {
    // The threads claim the cameras one by one (the calling thread too): one wake-up
    // per frame set, and no camera waits for a thread that is not running.
    std::vector<CameraObservations> out(work.size());
    workers_->Run(work.size(), [&](size_t k) {
      const auto& [i, f] = work[k];
      out[k] = camera_stages_[i].Process(f->image, sequence, time_s, f->timestamp_ns);
    });
    for (CameraObservations& o : out) frame_set_.cameras.push_back(std::move(o));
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
