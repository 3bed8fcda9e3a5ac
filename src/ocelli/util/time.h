#pragma once

#include <chrono>
#include <cstdint>

namespace ocelli {

// Monotonic clock in nanoseconds, for latencies and deadlines.
inline int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Wall clock in nanoseconds since the Unix epoch, for time stamps that cross machines.
inline int64_t WallNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class Stopwatch {
 public:
  Stopwatch() : start_ns_(MonotonicNs()) {}
  void Restart() { start_ns_ = MonotonicNs(); }
  int64_t ElapsedNs() const { return MonotonicNs() - start_ns_; }
  double ElapsedSeconds() const { return ElapsedNs() * 1e-9; }

 private:
  int64_t start_ns_;
};

}  // namespace ocelli
