// A camera node (the papers' "service application" on a remote PC, Bamrungthai & Sangveraphunsiri,
// sec. 2): owns its cameras, and per trigger captures, detects and tracks in 2-D on every camera
// and sends the observations to the main. Headless; survives the main going away (it
// re-registers when the main is back) and never blocks on the network.
//
// Threads: an I/O thread owns the DEALER socket (register, heartbeats, triggers,
// control, sending); a worker thread runs NodeCameras::Process per trigger. Between
// them two drop-oldest queues (triggers in, encoded messages out), every drop counted.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ocelli/cluster/messages.h"
#include "ocelli/cluster/security.h"
#include "ocelli/cluster/transport.h"
#include "ocelli/util/bounded_queue.h"
#include "ocelli/util/status.h"

namespace ocelli {

// What a node runs per trigger on all its cameras: capture, then the camera-side stage
// of the pipeline (detect + 2-D track). PipelineNodeCameras (pipeline_cameras.h) wires a
// FrameSource to one CameraStage per camera.
class NodeCameras {
 public:
  struct Output {
    std::vector<ObservationsMsg> observations;  // one per camera that captured
    // Images of this trigger, for thumbnails (may be empty; only asked for at low rate).
    std::vector<std::pair<CameraId, cv::Mat>> images;
  };
  virtual ~NodeCameras() = default;
  virtual std::vector<CameraInfo> cameras() const = 0;
  // Frames this source can give (-1: unbounded). Triggers beyond it are ignored.
  virtual int64_t num_frames() const = 0;
  virtual Output Process(int64_t sequence, double time_s, bool want_images) = 0;
  // One-time work before the first trigger (FrameSource::Prepare); the node registers,
  // and so is triggered, only after it.
  virtual void Prepare() {}
  // A main's CONTROL parameters and camera settings, applied between two Process calls
  // (on the same thread). Returns one line per parameter or setting that was refused
  // (unknown key, bad value, a source without settings); the rest is applied.
  virtual std::vector<std::string> ApplyControl(
      const std::map<std::string, std::string>& parameters,
      const std::vector<CameraSettings>& settings) {
    std::vector<std::string> refused;
    for (const auto& [k, v] : parameters)
      refused.push_back("parameter " + k + ": not supported by these cameras");
    for (const auto& c : settings)
      refused.push_back("camera " + std::to_string(c.camera_id.value) + ": no settings");
    return refused;
  }
};

// Registration retries, ms, while waiting for the next main after one ended its run
// (exit_when_main_ends = false): calmer than after a brief silence.
constexpr int64_t kWaitingForMainRegisterMs = 1000;

struct NodeOptions {
  NodeId node_id{1};
  std::string main_endpoint = "tcp://127.0.0.1:7100";
  // Plaintext, loopback only (security.h). Otherwise `keys` and `main_public_key`.
  bool insecure = false;
  CurveKeyPair keys;
  std::string main_public_key;
  std::string software_version = "ocelli 0.1.0";
  std::string calibration_hash;
  // Heartbeat to the main, ms; the main is taken as gone after main_timeout_ms of silence
  // and the node registers again (every register_retry_ms) until it answers.
  int heartbeat_ms = 100;
  int main_timeout_ms = 1000;
  int register_retry_ms = 100;
  int status_interval_ms = 1000;
  // When the main ends its run (Control SHUTDOWN): true, main_ended() turns true (the
  // node's process exits); false, the node waits quietly for the next main.
  bool exit_when_main_ends = true;
  // One thumbnail per camera every this many ms (0: none); long side at most this, px.
  int thumbnail_interval_ms = 0;
  int thumbnail_max_side_px = 320;
  // Queue bounds: triggers waiting for the worker, messages waiting for the socket.
  size_t trigger_queue = 16;
  size_t send_queue = 256;
  TransportOptions transport;
  std::string Validate() const;
};

struct NodeCounters {
  uint64_t triggers = 0;              // triggers received
  uint64_t trigger_drops = 0;         // dropped by the trigger queue (worker too slow)
  uint64_t frames = 0;                // triggers processed
  uint64_t sent = 0;                  // observation messages handed to ZeroMQ
  uint64_t send_drops = 0;            // dropped: send queue full or socket refusing
  uint64_t unregistered_drops = 0;    // observations made while the main did not know us
  uint64_t rejected = 0;              // malformed messages from the main
  uint64_t register_attempts = 0;     // REGISTER messages sent
  uint64_t free_running_skipped = 0;  // free-running frames skipped: the node was late
  uint64_t registrations = 0;         // accepted registrations (1 + reconnects to a new main)
  bool registered = false;
  std::string last_refusal;          // the main's reason, if it refused us
  uint64_t controls_applied = 0;     // CONTROL messages with parameters or settings applied
  std::string last_control_refusal;  // what the cameras refused of the last one, if any
};

class Node {
 public:
  Node(const NodeOptions& options, std::unique_ptr<NodeCameras> cameras);
  ~Node();  // stops
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // Connects and starts the threads. Errors: bad options, plaintext off loopback.
  Status Start();
  void Stop();
  NodeCounters counters() const;
  // The main said its run is over and exit_when_main_ends is set: time to exit.
  bool main_ended() const { return main_ended_.load(); }

 private:
  static void WarmUpImageCodecs();
  void IoLoop();
  void WorkerLoop();
  // A grab's full-resolution images, one per camera; a camera without one is reported
  // in the node's control refusal.
  void SendGrabs(int64_t sequence, const std::vector<std::pair<CameraId, cv::Mat>>& images);
  void ApplyPendingControls();  // worker thread, between frames
  void HandleMessage(const Message& message);
  void SendMessage(MessageBody body);  // from the I/O thread only
  std::string EncodeFromWorker(MessageBody body);

  NodeOptions options_;
  std::unique_ptr<NodeCameras> cameras_;
  std::vector<CameraInfo> camera_info_;
  zmq::context_t context_;
  std::unique_ptr<zmq::socket_t> socket_;
  Wakeup wakeup_;
  BoundedQueue<TriggerMsg> triggers_;
  BoundedQueue<std::string> outgoing_;
  std::atomic<bool> running_{false};
  std::atomic<bool> registered_{false};
  std::atomic<bool> main_ended_{false};
  bool waiting_for_main_ = false;  // I/O thread: the main ended, waiting quietly
  std::atomic<uint64_t> message_sequence_{0};
  std::atomic<int64_t> last_thumbnail_ns_{0};
  mutable std::mutex mutex_;
  NodeCounters counters_;
  // CONTROL parameters and camera settings wait here (I/O thread) for the worker, which
  // applies them between frames (under mutex_).
  std::vector<ControlMsg> pending_controls_;
  // Free-running mode (Control START with a period): the worker times its own frames.
  std::atomic<int64_t> free_start_wall_ns_{0};
  std::atomic<int64_t> free_period_ns_{0};
  // A grab asked for by the main (ControlMsg::grab): the first sequence to send in full
  // resolution, -1 for none.
  std::atomic<int64_t> grab_from_sequence_{-1};
  std::thread io_thread_;
  std::thread worker_thread_;
};

}  // namespace ocelli
