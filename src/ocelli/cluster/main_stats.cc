#include "ocelli/cluster/main_stats.h"

#include <algorithm>

namespace ocelli {

void MainStats::CountTrigger(int64_t wall_ns, int64_t next_sequence) {
  if (status_.triggers_sent == 0) status_.first_trigger_wall_ns = wall_ns;
  ++status_.triggers_sent;
  status_.next_sequence = next_sequence;
}

uint64_t MainStats::CountReject(const std::string& what) {
  ++status_.rejected;
  status_.last_reject = what;
  return status_.rejected;
}

void MainStats::RecordOutput(int64_t done_wall, int64_t done_mono, int64_t last_sent_wall) {
  ++status_.frame_sets_processed;
  status_.last_output_wall_ns = done_wall;
  if (last_sent_wall > 0) {
    const double ms = (done_wall - last_sent_wall) * 1e-6;
    if (latencies_ms_.size() < kLatencyWindow) {
      latencies_ms_.push_back(ms);
    } else {
      latencies_ms_[latency_next_] = ms;
      latency_next_ = (latency_next_ + 1) % kLatencyWindow;
    }
  }
  output_mono_ns_.push_back(done_mono);
  while (!output_mono_ns_.empty() && done_mono - output_mono_ns_.front() > kFpsWindowNs) {
    output_mono_ns_.pop_front();
  }
}

MainStatus MainStats::Snapshot() const {
  MainStatus s = status_;
  s.fps = static_cast<double>(output_mono_ns_.size());
  if (!latencies_ms_.empty()) {
    s.latency_p50_ms = LatencyPercentileMs(0.50);
    s.latency_p99_ms = LatencyPercentileMs(0.99);
  }
  return s;
}

}  // namespace ocelli
