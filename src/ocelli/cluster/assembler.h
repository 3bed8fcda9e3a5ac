// Frame-set assembly on the main: the observations of all cameras for one trigger
// sequence are gathered into a FrameSet. A frame set is released
//   - as soon as every expected camera has reported (complete), or
//   - when its deadline passes (the cameras still missing count as "not visible"),
// and always in sequence order, so 3-D tracking sees time go forward. A late or dead
// camera therefore delays a frame set by at most one deadline and never stalls the
// pipeline. At most `max_open` sets are open; opening one more releases the oldest
// early (counted). Observations for a set already released are dropped and counted.
//
// The deadline follows how late the cluster's observations actually come, as a jitter
// buffer does: it is `deadline_margin` times the latest arrival seen recently (measured
// from the set's opening, late observations included), never less than `deadline_ns`
// and never more than `max_deadline_ns`. A camera that is merely slow (its node
// starved of CPU for a moment) is then waited for, once it has shown how slow it gets,
// instead of being given up on in every later stall; a healthy cluster, whose
// observations come within milliseconds, keeps `deadline_ns`. The wait only matters for
// a set that lacks a camera: a complete set goes out at once whatever the deadline.
// What is remembered fades (half-life `arrival_half_life_ns`), so one bad minute does
// not keep the wait long for good.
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
  // a missing camera is given up on, ns, at least. Default 100 ms.
  int64_t deadline_ns = 100'000'000;
  // Open sets kept at most (older ones are released early). Default 64.
  size_t max_open = 64;
  // The most the deadline grows to when observations come late, ns (at most
  // deadline_ns: the deadline stays fixed). Default 400 ms: under the main's default
  // offline_after_ms (500), so a node that has stopped costs no more than before it is
  // declared offline.
  int64_t max_deadline_ns = 400'000'000;
  // The deadline is this many times the latest recent arrival.
  double deadline_margin = 2.0;
  // How fast the latest arrival is forgotten (halved every this many ns).
  int64_t arrival_half_life_ns = 60'000'000'000;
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
  uint64_t incomplete = 0;        // released at the deadline with cameras missing
  uint64_t forced = 0;            // released early because max_open sets were open
  uint64_t late = 0;              // observations for a set already released
  uint64_t duplicates = 0;        // a camera reporting twice for one set
  uint64_t unexpected = 0;        // a camera not expected in that set, or no such set
  int64_t deadline_ns = 0;        // the deadline now (AssemblerOptions: it follows arrivals)
  int64_t latest_arrival_ns = 0;  // the recent latest arrival it follows (decayed)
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
  // The deadline as it is now (deadline_ns .. max_deadline_ns).
  int64_t DeadlineNs() const;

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
  // An observation came `arrival_ns` after its set opened.
  void NoteArrival(int64_t arrival_ns, int64_t now_ns);

  AssemblerOptions options_;
  std::map<int64_t, Slot> open_;
  std::vector<AssembledSet> ready_;  // released early (forced), handed out by Poll
  int64_t last_released_ = -1;
  // When recently released sets opened (sequence -> ns), to measure late observations.
  std::map<int64_t, int64_t> released_opened_;
  // The latest recent arrival, decayed up to latest_arrival_at_ns_ (decay is applied as
  // observations come; with none coming, what was seen last is kept).
  double latest_arrival_ns_ = 0;
  int64_t latest_arrival_at_ns_ = 0;
  AssemblerStats stats_;
};

}  // namespace ocelli
