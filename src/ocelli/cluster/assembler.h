// Frame-set assembly on the main: the observations of all cameras for one trigger
// sequence are gathered into a FrameSet. A frame set is released
//   - as soon as every expected camera has reported (complete), or
//   - when its deadline passes (the cameras still missing count as "not visible"),
// and always in sequence order, so 3-D tracking sees time go forward. A late or dead
// camera therefore delays a frame set by at most one deadline and never stalls the
// pipeline. At most `max_open` sets are open; opening one more releases the oldest
// early (counted). Observations for a set already released are dropped and counted.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "ocelli/scene/frame_set.h"
#include "ocelli/util/ids.h"

namespace ocelli {

struct AssemblerOptions {
  // How long after a set opens (trigger sent, or first observation when free-running)
  // a missing camera is given up on, ns. Default 100 ms.
  int64_t deadline_ns = 100'000'000;
  // Open sets kept at most (older ones are released early). Default 64.
  size_t max_open = 64;
  std::string Validate() const;
};

struct AssembledSet {
  FrameSet frame_set;             // cameras sorted by id
  std::vector<CameraId> missing;  // expected but not received in time
  bool complete = false;
  int64_t opened_ns = 0;           // monotonic
  int64_t first_sent_wall_ns = 0;  // earliest node send time among its cameras (0: none)
  int64_t last_sent_wall_ns = 0;   // latest node send time
};

struct AssemblerStats {
  uint64_t opened = 0;
  uint64_t complete = 0;
  uint64_t incomplete = 0;  // released at the deadline with cameras missing
  uint64_t forced = 0;      // released early because max_open sets were open
  uint64_t late = 0;        // observations for a set already released
  uint64_t duplicates = 0;  // a camera reporting twice for one set
  uint64_t unexpected = 0;  // a camera not expected in that set, or no such set
};

class FrameSetAssembler {
 public:
  explicit FrameSetAssembler(const AssemblerOptions& options);

  // Opens the set `sequence`, expecting `cameras`. Ignored if already open or released.
  void Open(int64_t sequence, double time_s, std::vector<CameraId> cameras, int64_t now_ns);
  // Adds one camera's observations (the first one's time_s becomes the set's). If the set is not
  // open yet and `open_with` is given (free-running), it is opened with those cameras. Returns true
  // if used.
  bool Add(CameraObservations observations, double time_s, int64_t sent_wall_ns, int64_t now_ns,
           const std::vector<CameraId>* open_with = nullptr);
  // A camera went offline: open sets stop waiting for it.
  void ForgetCamera(CameraId camera);
  // Releases, in sequence order, every set that is complete or past its deadline.
  std::vector<AssembledSet> Poll(int64_t now_ns);
  // Earliest deadline among open sets.
  std::optional<int64_t> NextDeadlineNs() const;

  size_t open_count() const { return open_.size(); }
  int64_t last_released() const { return last_released_; }
  const AssemblerStats& stats() const { return stats_; }

 private:
  struct Slot {
    AssembledSet set;
    std::vector<CameraId> expected;
    std::map<CameraId, CameraObservations> received;
  };
  AssembledSet Release(Slot slot, bool forced);

  AssemblerOptions options_;
  std::map<int64_t, Slot> open_;
  std::vector<AssembledSet> ready_;  // released early (forced), handed out by Poll
  int64_t last_released_ = -1;
  AssemblerStats stats_;
};

}  // namespace ocelli
