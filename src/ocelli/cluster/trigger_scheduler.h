// When the main triggers, without sockets or clocks of its own: every decision takes the
// time as an argument, so it runs the same on the main's I/O thread and in a test with
// a fake clock.
//
// TriggerMode::kSequence: the main numbers the frames. A trigger is due when
//   - the cameras are there: at least one online, and before the first trigger every
//     camera of `wait_for_cameras` (afterwards a camera that drops out does not stop
//     the trigger; the assembler's deadline covers it),
//   - fewer than `max_in_flight` frame sets are between trigger and 3-D output (a slow
//     main throttles the trigger instead of dropping data),
//   - fewer than `num_frames` were triggered (0: unbounded), and
//   - the period 1/rate_hz has passed (rate 0: as fast as the in-flight bound allows);
//     after a stall the schedule restarts from now rather than bursting to catch up.
// The trigger fires the primary camera (the papers' software trigger to the camera
// whose hardware line fires the others); if it is not online, the lowest online camera.
//
// TriggerMode::kFreeRunning: once the cameras are there, one START with a common start
// time (kFreeRunningStartLeadNs ahead, so it reaches every node before frame 0) and the
// period; nodes time their frames themselves. A node that registers later gets the same
// START, so it labels its frames with the same frame indices.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "ocelli/cluster/messages.h"
#include "ocelli/util/ids.h"

namespace ocelli {

enum class TriggerMode { kSequence, kFreeRunning };

// How far ahead of the START message the free-running frame 0 is: long enough for the
// START to reach every node on a LAN (typically < 1 ms) even behind a busy main.
constexpr int64_t kFreeRunningStartLeadNs = 100'000'000;

struct TriggerSchedulerOptions {
  TriggerMode mode = TriggerMode::kSequence;
  double rate_hz = 30;                     // 0: as fast as frame sets complete (sequence mode only)
  int max_in_flight = 4;                   // triggered but not yet processed frame sets
  int64_t num_frames = 0;                  // 0: unbounded
  CameraId primary_camera{0};              // gets the firing trigger
  std::vector<CameraId> wait_for_cameras;  // all online before the first trigger
  double start_time_s = 0;                 // scene time of frame 0
  double frame_period_s = 1.0 / 30;        // scene time between frames
};

struct ScheduledTrigger {
  int64_t sequence = 0;
  double time_s = 0;              // scene time of the frame
  CameraId primary;               // the camera whose node gets fire = true
  std::vector<CameraId> cameras;  // the online cameras the frame set expects (sorted)
};

class TriggerScheduler {
 public:
  explicit TriggerScheduler(const TriggerSchedulerOptions& options);

  // Sequence mode: the trigger due at `now_mono_ns`, if any, given the online cameras
  // (sorted) and the frame sets in flight; consumes its sequence number. Free-running
  // mode: never a trigger.
  std::optional<ScheduledTrigger> NextTrigger(int64_t now_mono_ns,
                                              const std::vector<CameraId>& online_cameras,
                                              int in_flight);
  // Free-running mode: the START to send to every node, once, when the cameras are
  // there (the start time is `now_wall_ns` + kFreeRunningStartLeadNs). Sequence mode:
  // never.
  std::optional<ControlMsg> FreeRunningStart(int64_t now_wall_ns,
                                             const std::vector<CameraId>& online_cameras);
  // The START for a node that registers after free running began; nothing before.
  std::optional<ControlMsg> StartForLateNode() const;

  // Pauses or resumes triggering (the control app's stop / start of tracking). Sequence
  // mode: no trigger while paused, the next one due at once on resume, sequence numbers
  // and scene time go on where they stopped. Free-running mode: the returned STOP (on
  // pause) or START (on resume, with the original start time and period, so frame
  // indices stay those of the wall clock and never repeat) goes to every node; nothing
  // before free running began or when the state does not change.
  std::optional<ControlMsg> SetPaused(bool paused, int64_t now_mono_ns);
  bool paused() const { return paused_; }

  // When the next sequence trigger will be due (monotonic ns) if nothing else changes;
  // none when only an event can make one due (the cameras registering, a frame set
  // leaving the flight, a resume) or none will come (free-running mode, num_frames
  // reached). The main's I/O thread sleeps until then: a time in the past while the
  // in-flight bound holds triggers back would be a busy loop.
  std::optional<int64_t> NextDueNs(const std::vector<CameraId>& online_cameras,
                                   int in_flight) const;
  int64_t next_sequence() const { return next_sequence_; }
  bool started() const { return triggering_started_; }
  // The trigger period, ns (0 for rate 0).
  int64_t period_ns() const { return period_ns_; }

 private:
  // Whether the cameras allow triggering now (at least one online; before the first
  // trigger, every camera of wait_for_cameras).
  bool CamerasAllowTriggering(const std::vector<CameraId>& online_cameras) const;
  // The same, latching triggering_started_ once true.
  bool CamerasReady(const std::vector<CameraId>& online_cameras);
  // Sequence mode only: no trigger whatever the time (paused, num_frames reached, the
  // in-flight bound); true in free-running mode.
  bool SequenceHeldBack(int in_flight) const;
  ControlMsg Start() const;

  TriggerSchedulerOptions options_;
  int64_t period_ns_ = 0;
  int64_t next_sequence_ = 0;
  int64_t next_trigger_ns_ = 0;
  bool triggering_started_ = false;
  bool free_running_started_ = false;
  bool paused_ = false;
  int64_t free_start_wall_ns_ = 0;
};

}  // namespace ocelli
