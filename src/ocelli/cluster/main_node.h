// The main (the papers' "control application" PC, Bamrungthai & Sangveraphunsiri, sec. 2;
// Sangveraphunsiri et al. 2009, fig. 7): accepts camera nodes, sends the software trigger,
// assembles the nodes' observations into frame sets by trigger sequence with a deadline, runs the
// main-side stage (reconstruct + 3-D track) on each and hands the markers to a sink.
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
// Threads: an I/O thread owns the ROUTER (and the ZAP handler); a processing thread runs
// the frame-set processor and the sink. status() and latest() are safe from any thread:
// they are the snapshot API of the control app.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ocelli/cluster/assembler.h"
#include "ocelli/cluster/messages.h"
#include "ocelli/cluster/security.h"
#include "ocelli/cluster/transport.h"
#include "ocelli/scene/marker3d.h"
#include "ocelli/util/bounded_queue.h"
#include "ocelli/util/status.h"

namespace ocelli {

// The main-side stage: a frame set in, markers out (MainStage::Process).
using FrameSetProcessor = std::function<std::vector<Marker3d>(const FrameSet&)>;
// Called on the processing thread for every processed frame set, in sequence order.
using MarkerSink = std::function<void(const AssembledSet&, const std::vector<Marker3d>&)>;

enum class TriggerMode { kSequence, kFreeRunning };

struct MainOptions {
  // Endpoints the ROUTER binds (several for several interfaces). A port of `*` lets the
  // system choose a free one; MainStatus::endpoints tells which.
  std::vector<std::string> bind_endpoints = {"tcp://127.0.0.1:7100"};
  // Plaintext, loopback only. Otherwise `keys` and the allow-list of node keys.
  bool insecure = false;
  CurveKeyPair keys;
  std::vector<AllowedKey> allowed_nodes;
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

struct OfflinePeriod {
  int64_t from_wall_ns = 0;
  int64_t to_wall_ns = 0;  // 0: still offline
  int64_t first_missed_sequence = -1;
  int64_t frame_sets_missed = 0;  // frame sets assembled without this node
};

struct NodeState {
  NodeId node_id;
  bool online = false;
  std::vector<CameraInfo> cameras;
  std::string software_version;
  std::string calibration_hash;
  std::string user;  // the allow-list name of its CURVE key
  int64_t registered_wall_ns = 0;
  int64_t last_seen_wall_ns = 0;
  uint64_t registrations = 0;
  uint64_t messages = 0;
  uint64_t observations = 0;
  uint64_t rejected = 0;                       // malformed or invalid messages from it
  uint64_t send_drops = 0;                     // messages to it that ZeroMQ refused
  StatusMsg last_status;                       // what the node reported about itself
  std::vector<OfflinePeriod> offline_periods;  // the gaps, newest last (at most 16)
};

struct MainStatus {
  bool running = false;
  std::vector<std::string> endpoints;  // as bound (a `*` port resolved)
  int64_t triggers_sent = 0;
  int64_t next_sequence = 0;
  uint64_t frame_sets_processed = 0;
  uint64_t process_drops = 0;  // frame sets dropped by the processing queue
  uint64_t rejected = 0;       // all malformed messages
  uint64_t rejected_unknown_peer = 0;
  uint64_t refused_keys = 0;  // CURVE handshakes refused by the ZAP handler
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

struct LatestMarkers {
  int64_t sequence = -1;
  double time_s = 0;
  std::vector<CameraId> cameras;  // cameras in the frame set
  std::vector<Marker3d> markers;
};

nlohmann::json ToJson(const MainStatus& status);

class Main {
 public:
  Main(const MainOptions& options, FrameSetProcessor processor, MarkerSink sink = nullptr);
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
  // Sends a control message to one node (or to all with an invalid id), from any thread.
  void SendControl(NodeId node, ControlMsg control);

 private:
  void IoLoop();
  void ProcessLoop();
  void HandleFrame(const std::string& routing_id, std::string_view bytes, const std::string& user);
  void HandleRegister(const std::string& routing_id, const Message& m);
  void Reject(const std::string& routing_id, NodeId known, const std::string& what);
  void SendTo(const std::string& routing_id, MessageBody body);
  void UpdateOnline(int64_t now_mono);
  std::vector<CameraId> OnlineCameras() const;  // with mutex_ held
  void SendTrigger(int64_t now_mono);

  MainOptions options_;
  FrameSetProcessor processor_;
  MarkerSink sink_;
  zmq::context_t context_;
  std::unique_ptr<ZapHandler> zap_;
  std::unique_ptr<zmq::socket_t> router_;
  Wakeup wakeup_;
  FrameSetAssembler assembler_;
  BoundedQueue<AssembledSet> process_queue_;
  std::atomic<bool> running_{false};
  std::atomic<bool> finished_{false};
  std::atomic<int> in_flight_{0};
  std::atomic<uint64_t> message_sequence_{0};
  int64_t next_sequence_ = 0;    // I/O thread
  int64_t next_trigger_ns_ = 0;  // I/O thread
  int64_t released_total_ = 0;   // I/O thread
  bool free_running_started_ = false;
  bool triggering_started_ = false;
  int64_t free_start_wall_ns_ = 0;

  mutable std::mutex mutex_;                           // guards everything below
  std::map<int64_t, NodeState> nodes_;                 // by node id
  std::map<std::string, int64_t> node_of_routing_id_;  // current connections
  std::map<int64_t, std::string> routing_id_of_node_;
  std::map<int64_t, int64_t> last_seen_mono_;  // by node id
  std::map<std::string, int64_t> reregister_sent_mono_;
  MainStatus counters_;
  LatestMarkers latest_;
  std::map<CameraId, ThumbnailMsg> thumbnails_;
  std::vector<std::pair<NodeId, ControlMsg>> pending_control_;
  std::vector<double> latencies_ms_;  // ring of the last 1000
  size_t latency_next_ = 0;
  std::vector<int64_t> processed_times_ns_;  // for fps
  std::thread io_thread_;
  std::thread process_thread_;
};

}  // namespace ocelli
