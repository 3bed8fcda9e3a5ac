// The main's figures: counters of triggers, rejections and drops, and rolling windows of
// the frame sets leaving the processor (latency percentiles, frame sets per second),
// gathered into MainStatus, the control app's view (ToJson in main_node.h). No clock of
// its own: every time is an argument. Not thread-safe (the main guards it with its
// mutex).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "ocelli/cluster/assembler.h"
#include "ocelli/cluster/node_registry.h"
#include "ocelli/util/stats.h"

namespace ocelli {

struct MainStatus {
  bool running = false;
  bool paused = false;                 // triggering paused (Main::SetPaused)
  std::vector<std::string> endpoints;  // as bound (a `*` port resolved)
  int64_t triggers_sent = 0;
  int64_t next_sequence = 0;
  uint64_t frame_sets_processed = 0;
  uint64_t process_drops = 0;  // frame sets dropped by the processing queue
  uint64_t rejected = 0;       // all malformed messages
  uint64_t rejected_unknown_peer = 0;
  uint64_t refused_registrations = 0;  // REGISTERs refused (wrong version, camera clash, key)
  uint64_t refused_keys = 0;           // CURVE handshakes refused by the ZAP handler
  std::vector<std::string> recent_refusals;
  std::string last_reject;  // the last rejection's message
  AssemblerStats assembler;
  double fps = 0;                     // frame sets per second over the last second
  int64_t first_trigger_wall_ns = 0;  // when triggering began
  int64_t last_output_wall_ns = 0;    // when the newest frame set left the processor
  double latency_p50_ms = 0;          // node send (last camera) -> 3-D output, last 1000 sets
  double latency_p99_ms = 0;
  std::vector<NodeState> nodes;
};

// Latencies kept for the percentiles: the last 1000 frame sets, half a minute at 30 Hz,
// enough for a stable p99 and recent enough to show a change.
constexpr size_t kLatencyWindow = 1000;
// The frame-rate window: MainStatus::fps counts the outputs in the last second before
// the newest output.
constexpr int64_t kFpsWindowNs = 1'000'000'000;

class MainStats {
 public:
  void SetRunning(bool running) { status_.running = running; }
  void SetPaused(bool paused) { status_.paused = paused; }
  void SetEndpoints(std::vector<std::string> endpoints) {
    status_.endpoints = std::move(endpoints);
  }
  // A trigger sent at `wall_ns`; `next_sequence` is the scheduler's after it.
  void CountTrigger(int64_t wall_ns, int64_t next_sequence);
  // A rejected message; returns the count of all rejections so far.
  uint64_t CountReject(const std::string& what);
  void CountUnknownPeer() { ++status_.rejected_unknown_peer; }
  void CountRefusedRegistration() { ++status_.refused_registrations; }
  void CountProcessDrop() { ++status_.process_drops; }
  void SetAssembler(const AssemblerStats& stats) { status_.assembler = stats; }
  void SetRefusedKeys(uint64_t refused) { status_.refused_keys = refused; }
  // A frame set left the processor at done_wall_ns / done_mono_ns; its last camera's
  // node sent at last_sent_wall_ns (0: unknown, no latency recorded).
  void RecordOutput(int64_t done_wall_ns, int64_t done_mono_ns, int64_t last_sent_wall_ns);

  // The counters, windows folded in; nodes and recent refusals are the caller's.
  MainStatus Snapshot() const;
  double LatencyPercentileMs(double p) const { return Percentile(latencies_ms_, p); }

 private:
  MainStatus status_;
  std::vector<double> latencies_ms_;    // ring of the last kLatencyWindow
  size_t latency_next_ = 0;             // the oldest once the ring is full
  std::deque<int64_t> output_mono_ns_;  // outputs in the fps window
};

}  // namespace ocelli
