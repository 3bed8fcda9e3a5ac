// The main (the papers' "control application" PC: Bamrungthai & Sangveraphunsiri, "A
// PC-cluster based multi-camera system for real-time multiple objects tracking", sec. 2;
// Sangveraphunsiri, Uttamang & Pedpunsri, "A multi-camera system on PC-cluster for
// real-time 3-D tracking", fig. 7):
// accepts camera nodes, sends the software trigger, assembles the nodes' observations
// into frame sets by trigger sequence with a deadline, runs the main-side stage
// (reconstruct + 3-D track) on each and hands the markers to a sink.
//
// Triggering (TriggerMode::kSequence): the main numbers the frames. Each trigger goes to
// every online node; `fire` is set only for the node of the primary camera, the papers'
// software trigger to the primary camera whose hardware line fires the others (simulated
// cameras simply render the triggered frame index). At most `max_in_flight` frame sets
// are between trigger and 3-D output, so a slow main throttles the trigger instead of
// dropping data. TriggerMode::kFreeRunning: the main sends START with a common start time
// and period; nodes time their frames themselves and label them with the frame index of
// their exposure time stamp, and the main assembles by that index.
//
// Faults: a node that is silent for `offline_after_ms` is marked offline and its cameras
// stop being waited for (until then, the deadline bounds the wait); when it registers
// again it is used from the next trigger. Every loss is counted in MainStatus.
//
// Structure: NodeRegistry (node_registry.h) keeps the nodes, TriggerScheduler
// (trigger_scheduler.h) decides when to trigger, MainStats (main_stats.h) keeps the
// figures; Main owns the sockets and the threads and wires them together.
//
// Threads: an I/O thread owns the ROUTER (and the ZAP handler) and is the only one that
// sends; a processing thread runs the frame-set processor and the sink. One mutex guards
// what other threads read (registry, stats, latest markers, thumbnails, pending control
// messages); nothing is sent or logged while it is held: what to send is collected
// under it and sent after. status() and latest() are safe from any thread: they are the
// snapshot API of the control app.
#pragma once

#include <spdlog/common.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ocelli/cluster/assembler.h"
#include "ocelli/cluster/main_stats.h"
#include "ocelli/cluster/messages.h"
#include "ocelli/cluster/node_registry.h"
#include "ocelli/cluster/security.h"
#include "ocelli/cluster/transport.h"
#include "ocelli/cluster/trigger_scheduler.h"
#include "ocelli/scene/marker3d.h"
#include "ocelli/scene/tracked_set.h"
#include "ocelli/util/bounded_queue.h"
#include "ocelli/util/log_limiter.h"
#include "ocelli/util/status.h"

namespace ocelli {

// The main-side stage: a frame set in, markers out (MainStage::Process).
using FrameSetProcessor = std::function<TrackedSet(const FrameSet&)>;
// Called on the processing thread for every processed frame set, in sequence order.
using TrackedSetSink = std::function<void(const AssembledSet&, const TrackedSet&)>;

// TriggerMode (trigger_scheduler.h): kSequence or kFreeRunning.

struct MainOptions {
  // Endpoints the ROUTER binds (several for several interfaces). A port of `*` lets the
  // system choose a free one; MainStatus::endpoints tells which.
  std::vector<std::string> bind_endpoints = {"tcp://127.0.0.1:7100"};
  // Plaintext, loopback only. Otherwise `keys` and the allow-list of node keys.
  bool insecure = false;
  CurveKeyPair keys;
  std::vector<AllowedKey> allowed_nodes;
  // Node id -> the allow-list name of the only key that may register it (the config's
  // node_keys). Empty: each id is bound to the first key it registers with.
  std::map<int64_t, std::string> node_keys;
  std::string calibration_hash;  // nodes with another non-empty hash are refused

  TriggerMode trigger_mode = TriggerMode::kSequence;
  double rate_hz = 30;         // trigger rate; 0 = as fast as frame sets complete
  int max_in_flight = 4;       // triggered but not yet processed frame sets
  int64_t num_frames = 0;      // stop triggering after this many (0: unbounded)
  CameraId primary_camera{0};  // gets the firing trigger; the others follow
  // Do not trigger before all these cameras are online (empty: as soon as one is).
  std::vector<CameraId> wait_for_cameras;
  double start_time_s = 0;           // scene time of frame 0
  double frame_period_s = 1.0 / 30;  // scene time between frames (and free-running period)

  AssemblerOptions assembler;  // deadline for late cameras
  int heartbeat_ms = 100;      // to every node
  int offline_after_ms = 500;  // silence after which a node is offline
  size_t process_queue = 8;    // frame sets waiting for the processor (drop-oldest)
  TransportOptions transport;
  std::string Validate() const;
};

// OfflinePeriod and NodeState: node_registry.h. MainStatus: main_stats.h.

struct LatestMarkers {
  int64_t sequence = -1;
  double time_s = 0;
  std::vector<CameraId> cameras;  // cameras in the frame set
  std::vector<Marker3d> markers;
  std::vector<BodyPose> bodies;
};

nlohmann::json ToJson(const MainStatus& status);

class Main {
 public:
  Main(const MainOptions& options, FrameSetProcessor processor, TrackedSetSink sink = nullptr);
  ~Main();
  Main(const Main&) = delete;
  Main& operator=(const Main&) = delete;

  // Binds and starts. Errors: bad options, plaintext off loopback, address in use.
  Status Start();
  void Stop();
  // True once num_frames frame sets have been processed (or released as lost).
  bool Finished() const { return finished_.load(); }
  // Blocks until Finished() or the timeout; returns Finished().
  bool WaitFinished(double timeout_s) const;

  // Snapshot API (any thread), e.g. for the control app.
  MainStatus status() const;
  LatestMarkers latest() const;
  // The newest thumbnail of a camera, if any node sent one.
  std::optional<ThumbnailMsg> thumbnail(CameraId camera) const;
  // Asks every online node for one full-resolution image of each camera, all of the same
  // frame (the first triggered from now on); returns that frame's sequence. grab() then
  // gives each camera's image once it has come (its sequence >= the one returned).
  int64_t RequestGrab();
  std::optional<ThumbnailMsg> grab(CameraId camera) const;
  // Sends a control message to one node (or to all with an invalid id), from any thread.
  void SendControl(NodeId node, ControlMsg control);
  // Stops or resumes triggering, from any thread (TriggerScheduler::SetPaused): the
  // nodes, the 2-D and 3-D tracks stay; frame sets simply stop coming.
  void SetPaused(bool paused);
  // Replaces the processor from the next frame set on (a new rig applied from the
  // control app), from any thread; the old one finishes the set it is working on.
  void SetProcessor(FrameSetProcessor processor);

 private:
  // A message to send once the mutex is released; `node` (invalid for a peer that is
  // not registered) is charged with a send drop if ZeroMQ refuses it.
  struct Outgoing {
    std::string routing_id;
    NodeId node;
    MessageBody body;
  };
  // What the I/O thread does after releasing the mutex: sends, then logs.
  struct Outbox {
    std::vector<Outgoing> messages;
    std::vector<std::pair<spdlog::level::level_enum, std::string>> logs;
  };

  void IoLoop();
  void ProcessLoop();
  // The steps of one I/O loop iteration, with mutex_ held; they only fill `out`.
  void HandleFrame(const std::string& routing_id, std::string_view bytes, const std::string& user,
                   Outbox* out);
  void HandleRegister(const std::string& routing_id, const Message& m, const std::string& user,
                      Outbox* out);
  void Reject(NodeId known, const std::string& what, Outbox* out);
  void Queue(const std::string& routing_id, MessageBody body, Outbox* out) const;
  void MarkSilentOffline(int64_t now_mono, Outbox* out);
  void Trigger(const ScheduledTrigger& trigger, int64_t now_mono, Outbox* out);
  // Without the mutex: sends and logs what `out` holds, then charges the send drops.
  void Flush(Outbox* out);

  MainOptions options_;
  FrameSetProcessor processor_;
  TrackedSetSink sink_;
  zmq::context_t context_;
  std::unique_ptr<ZapHandler> zap_;
  LogLimiter refusal_log_;              // refused registrations: once, then counted
  LogLimiter late_log_{1'000'000'000};  // late observations: per camera, once a second
  std::unique_ptr<zmq::socket_t> router_;
  Wakeup wakeup_;
  Deadline deadline_;
  // I/O thread only.
  FrameSetAssembler assembler_;
  // Wall time each recent trigger was sent (sequence -> ns), to say how late a late
  // observation was; pruned as sets are released.
  std::map<int64_t, int64_t> trigger_wall_;
  TriggerScheduler scheduler_;
  BoundedQueue<AssembledSet> process_queue_;
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  std::atomic<int> in_flight_{0};
  std::atomic<bool> pause_requested_{false};
  std::mutex next_processor_mutex_;  // guards next_processor_
  FrameSetProcessor next_processor_;
  std::atomic<bool> has_next_processor_{false};
  std::atomic<uint64_t> message_sequence_{0};

  mutable std::mutex mutex_;  // guards everything below
  NodeRegistry registry_;
  MainStats stats_;
  LatestMarkers latest_;
  std::map<CameraId, ThumbnailMsg> thumbnails_;
  std::map<CameraId, ThumbnailMsg> grabs_;  // the newest full-resolution image per camera
  std::vector<std::pair<NodeId, ControlMsg>> pending_control_;
  std::thread io_thread_;
  std::thread process_thread_;
};

}  // namespace ocelli
