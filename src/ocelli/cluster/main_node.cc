#include "ocelli/cluster/main_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
// Rejections logged per peer before the log thins out to every kRejectLogEvery-th: a
// hostile or broken peer must not flood the log, but the first ones say what is wrong.
constexpr uint64_t kRejectLogFirst = 20;
constexpr uint64_t kRejectLogEvery = 1000;
// The I/O loop sleeps at most this long even when no timer is due: silence (offline
// nodes) is checked once per iteration, so this bounds how late it is noticed beyond
// the heartbeat tick.
constexpr int64_t kMaxPollWaitNs = 20 * kNsPerMs;
// Messages read per poll before the timers get their turn: a flood of messages must not
// starve the trigger and the heartbeats.
constexpr int kMaxReceivesPerPoll = 1000;
// How long the processing thread waits for a frame set before it looks at running_.
constexpr auto kProcessPopTimeout = std::chrono::milliseconds(50);
// Free running, a grab asks for the frame this many frames after the newest processed
// one: the request reaches every node before that frame is exposed (frames are >= 1 ms
// apart, a LAN delivers in well under that) even behind the processing delay.
constexpr int64_t kFreeRunningGrabLeadFrames = 5;
// How long closing the main's socket may wait for the SHUTDOWN to reach the nodes.
constexpr int kShutdownLingerMs = 500;
constexpr int kShutdownGraceMs = 100;
// WaitFinished's polling interval: a fraction of a frame period at 30 Hz.
constexpr auto kWaitFinishedPoll = std::chrono::milliseconds(5);

TriggerSchedulerOptions SchedulerOptionsOf(const MainOptions& o) {
  TriggerSchedulerOptions s;
  s.mode = o.trigger_mode;
  s.rate_hz = o.rate_hz;
  s.max_in_flight = o.max_in_flight;
  s.num_frames = o.num_frames;
  s.primary_camera = o.primary_camera;
  s.wait_for_cameras = o.wait_for_cameras;
  s.start_time_s = o.start_time_s;
  s.frame_period_s = o.frame_period_s;
  return s;
}
}  // namespace

std::string MainOptions::Validate() const {
  if (bind_endpoints.empty()) return "no endpoint to bind";
  if (!insecure && (keys.secret_z85.empty() || allowed_nodes.empty())) {
    return "CURVE needs the main's key pair and an allow-list of node keys (or --insecure on "
           "loopback)";
  }
  if (!(rate_hz >= 0) || !std::isfinite(rate_hz)) return "rate_hz must be >= 0";
  if (max_in_flight < 1) return "max_in_flight must be >= 1";
  if (num_frames < 0) return "frames must be >= 0";
  if (!(frame_period_s > 0)) return "frame_period_s must be > 0";
  if (trigger_mode == TriggerMode::kFreeRunning && rate_hz <= 0)
    return "free-running needs rate_hz > 0";
  if (heartbeat_ms <= 0 || offline_after_ms <= heartbeat_ms) {
    return "heartbeat_ms must be > 0 and offline_after_ms > heartbeat_ms";
  }
  if (process_queue == 0) return "process_queue must be > 0";
  std::map<std::string, int64_t> node_of_key;
  for (const auto& [id, key] : node_keys) {
    if (id <= kMainNodeId) return "node_keys: node ids are >= 1";
    bool allowed = false;
    for (const AllowedKey& a : allowed_nodes) allowed |= a.name == key;
    if (!allowed) return "node_keys: node " + std::to_string(id) + ": no key '" + key + "' allowed";
    if (!node_of_key.emplace(key, id).second) {
      return "node_keys: key '" + key + "' is given to nodes " + std::to_string(node_of_key[key]) +
             " and " + std::to_string(id);
    }
  }
  return assembler.Validate();
}

Main::Main(const MainOptions& options, FrameSetProcessor processor, TrackedSetSink sink)
    : options_(options),
      processor_(std::move(processor)),
      sink_(std::move(sink)),
      context_(1),
      assembler_(options.assembler),
      scheduler_(SchedulerOptionsOf(options)),
      // Never smaller than the frame sets allowed in flight: in sequence mode nothing is
      // dropped for want of room, the trigger waits instead.
      process_queue_(std::max<size_t>(options.process_queue,
                                      static_cast<size_t>(std::max(1, options.max_in_flight)))),
      registry_(static_cast<int64_t>(options.offline_after_ms) * kNsPerMs,
                options.calibration_hash) {
  OCELLI_CHECK(processor_ != nullptr);
  registry_.SetKeyBindings(options.node_keys);
}

Main::~Main() { Stop(); }

Status Main::Start() {
  const std::string error = options_.Validate();
  if (!error.empty()) return Status::InvalidArgument("main: " + error);
  for (const std::string& ep : options_.bind_endpoints) {
    Status s = CheckEndpointSecurity(ep, options_.insecure);
    if (!s.ok()) return s;
  }
  // The ZAP handler must exist before a CURVE socket binds, or libzmq lets every key in.
  if (!options_.insecure) zap_ = std::make_unique<ZapHandler>(context_, options_.allowed_nodes);
  router_ = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::router);
  ApplyTransportOptions(*router_, options_.transport);
  // Sends to a vanished node fail (counted) instead of disappearing silently.
  router_->set(zmq::sockopt::router_mandatory, 1);
  if (!options_.insecure) MakeCurveServer(*router_, options_.keys);
  std::vector<std::string> bound;
  for (const std::string& ep : options_.bind_endpoints) {
    try {
      router_->bind(ep);
      bound.push_back(router_->get(zmq::sockopt::last_endpoint));
    } catch (const zmq::error_t& e) {
      router_.reset();
      zap_.reset();
      return Status::IoError("main: cannot bind '" + ep + "': " + e.what());
    }
  }
  running_ = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stats_.SetRunning(true);
    stats_.SetEndpoints(bound);
  }
  io_thread_ = std::thread([this] { IoLoop(); });
  process_thread_ = std::thread([this] { ProcessLoop(); });
  std::string listening;
  for (const std::string& ep : bound) listening += (listening.empty() ? "" : ", ") + ep;
  spdlog::info("main: listening on {} ({})", listening,
               options_.insecure
                   ? "PLAINTEXT"
                   : "CURVE, " + std::to_string(options_.allowed_nodes.size()) + " allowed key(s)");
  return Status::Ok();
}

void Main::Stop() {
  if (!running_.exchange(false)) return;
  process_queue_.Close();
  wakeup_.Signal();
  if (io_thread_.joinable()) io_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  // The nodes hear that the run is over (and exit, or wait quietly, as configured)
  // instead of finding the main silent and registering in a loop.
  {
    Outbox out;
    ControlMsg bye;
    bye.command = ControlMsg::Command::kShutdown;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const NodeRegistry::Route& r : registry_.OnlineRoutes()) Queue(r.routing_id, bye, &out);
    }
    Flush(&out);
    // The socket stays open a moment so ZeroMQ's I/O thread puts the SHUTDOWN on the
    // wire (closing at once lost it now and then, linger or not), then lingers.
    std::this_thread::sleep_for(std::chrono::milliseconds(kShutdownGraceMs));
    router_->set(zmq::sockopt::linger, kShutdownLingerMs);
  }
  router_.reset();
  zap_.reset();
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.SetRunning(false);
}

bool Main::WaitFinished(double timeout_s) const {
  const int64_t until = MonotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
  while (!finished_ && MonotonicNs() < until) std::this_thread::sleep_for(kWaitFinishedPoll);
  return finished_;
}

void Main::SendControl(NodeId node, ControlMsg control) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_control_.emplace_back(node, std::move(control));
  }
  wakeup_.Signal();
}

void Main::SetProcessor(FrameSetProcessor processor) {
  std::lock_guard<std::mutex> lock(next_processor_mutex_);
  next_processor_ = std::move(processor);
  has_next_processor_ = true;
}

void Main::SetPaused(bool paused) {
  pause_requested_ = paused;
  wakeup_.Signal();
}

void Main::Queue(const std::string& routing_id, MessageBody body, Outbox* out) const {
  out->messages.push_back({routing_id, registry_.NodeOf(routing_id), std::move(body)});
}

void Main::Flush(Outbox* out) {
  std::vector<NodeId> dropped;
  for (Outgoing& o : out->messages) {
    Message m{NodeId(kMainNodeId), ++message_sequence_, WallNs(), std::move(o.body)};
    if (!SendToPeerNoWait(*router_, o.routing_id, Encode(m)) && o.node.valid()) {
      dropped.push_back(o.node);
    }
  }
  out->messages.clear();
  for (const auto& [level, line] : out->logs) spdlog::log(level, "main: {}", line);
  out->logs.clear();
  if (dropped.empty()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (NodeId id : dropped) registry_.CountSendDrop(id);
}

void Main::Reject(NodeId known, const std::string& what, Outbox* out) {
  uint64_t n = stats_.CountReject(what);
  if (known.valid()) n = registry_.CountRejected(known);
  if (n <= kRejectLogFirst || n % kRejectLogEvery == 0) {
    out->logs.emplace_back(spdlog::level::warn,
                           fmt::format("rejected message ({} so far from this peer): {}", n, what));
  }
}

void Main::HandleRegister(const std::string& routing_id, const Message& m, const std::string& user,
                          Outbox* out) {
  const auto& reg = std::get<RegisterMsg>(m.body);
  const std::string who = "node " + std::to_string(m.node_id.value);
  const NodeRegistry::Registration r =
      registry_.Register(routing_id, m.node_id, reg, user, MonotonicNs(), WallNs());
  if (!r.accepted) {
    stats_.CountRefusedRegistration();
    // A misconfigured node retries every second: said once, then counted.
    if (std::optional<uint64_t> n = refusal_log_.Admit(who + ": " + r.reason, MonotonicNs())) {
      out->logs.emplace_back(
          spdlog::level::err,
          "refused registration of " + who + ": " + r.reason +
              (*n > 1 ? " (" + std::to_string(*n) + " times since the last message)" : ""));
    }
    Queue(routing_id, RegisterAckMsg{false, r.reason, 0, 0}, out);
    return;
  }
  Queue(routing_id,
        RegisterAckMsg{true, "", static_cast<uint32_t>(options_.heartbeat_ms),
                       static_cast<uint32_t>(options_.offline_after_ms)},
        out);
  if (std::optional<ControlMsg> start = scheduler_.StartForLateNode()) {
    Queue(routing_id, *start, out);
  }
  if (r.came_online) {
    std::string cams;
    for (const CameraInfo& c : reg.cameras) {
      cams.push_back(' ');
      cams.append(std::to_string(c.camera_id.value));
    }
    const NodeState* node = registry_.Find(m.node_id);
    const std::string key = node && !node->user.empty() ? ", key " + node->user : "";
    out->logs.emplace_back(spdlog::level::info, fmt::format("{} online (cameras{}; {}{})", who,
                                                            cams, reg.software_version, key));
  }
}

void Main::HandleFrame(const std::string& routing_id, std::string_view bytes,
                       const std::string& user, Outbox* out) {
  const NodeId known = registry_.NodeOf(routing_id);
  const std::string peer =
      known.valid() ? "node " + std::to_string(known.value)
                    : std::string("unregistered peer") + (user.empty() ? "" : " '" + user + "'");
  Result<Message> m = Decode(bytes, peer);
  if (!m.ok()) return Reject(known, m.status().message(), out);
  const int64_t now = MonotonicNs();
  if (std::holds_alternative<RegisterMsg>(m->body))
    return HandleRegister(routing_id, *m, user, out);
  if (!known.valid()) {
    // A node from before a restart of the main, or one we took for offline: ask it to
    // register again.
    stats_.CountUnknownPeer();
    if (registry_.ShouldAskToReregister(routing_id, now)) {
      ControlMsg c;
      c.command = ControlMsg::Command::kReregister;
      Queue(routing_id, c, out);
    }
    return;
  }
  if (m->node_id != known) {
    return Reject(known,
                  peer + ": message claims to come from node " + std::to_string(m->node_id.value),
                  out);
  }
  registry_.Seen(known, now, WallNs());
  switch (m->type()) {
    case MessageType::kHeartbeat:
      break;
    case MessageType::kObservations: {
      auto& obs = std::get<ObservationsMsg>(m->body);
      const CameraId camera = obs.observations.camera_id;
      if (!registry_.HasCamera(known, camera)) {
        return Reject(known,
                      peer + ": observations for camera " + std::to_string(camera.value) +
                          ", which it did not register",
                      out);
      }
      registry_.CountObservations(known);
      std::vector<CameraId> online;
      const bool free = options_.trigger_mode == TriggerMode::kFreeRunning;
      if (free) online = registry_.OnlineCameras();
      const int64_t sequence = obs.observations.sequence;
      if (sequence <= assembler_.last_released()) {
        // Counted by the assembler; said here with how late, to tell a slow node (sent
        // late) from a slow main or network (sent in time, received late).
        auto t = trigger_wall_.find(sequence);
        const std::string cam = std::to_string(camera.value);
        if (t != trigger_wall_.end()) {
          if (std::optional<uint64_t> n = late_log_.Admit("camera " + cam, now)) {
            out->logs.emplace_back(
                spdlog::level::warn,
                fmt::format("late observation: camera {} (node {}), frame set {}: sent {:.1f} ms "
                            "after its trigger, received {:.1f} ms after ({} late since the "
                            "last message)",
                            cam, known.value, sequence, (m->sent_wall_ns - t->second) * 1e-6,
                            (WallNs() - t->second) * 1e-6, *n));
          }
        }
      }
      assembler_.Add(std::move(obs.observations), obs.time_s, m->sent_wall_ns, now,
                     free ? &online : nullptr);
      break;
    }
    case MessageType::kStatus:
      registry_.SetReportedStatus(known, std::get<StatusMsg>(m->body));
      break;
    case MessageType::kThumbnail: {
      auto& th = std::get<ThumbnailMsg>(m->body);
      if (th.full_resolution) {
        grabs_[th.camera_id] = std::move(th);
      } else {
        thumbnails_[th.camera_id] = std::move(th);
      }
      break;
    }
    default:
      Reject(known, peer + ": nodes do not send " + MessageTypeName(m->type()), out);
  }
}

void Main::MarkSilentOffline(int64_t now, Outbox* out) {
  for (const NodeRegistry::WentOffline& w :
       registry_.MarkSilentOffline(now, WallNs(), scheduler_.next_sequence())) {
    for (CameraId c : w.cameras) assembler_.ForgetCamera(c);
    out->logs.emplace_back(
        spdlog::level::warn,
        fmt::format("node {} offline (silent for {} ms); its cameras count as not visible",
                    w.node_id.value, w.silent_ns / kNsPerMs));
  }
}

void Main::Trigger(const ScheduledTrigger& t, int64_t now, Outbox* out) {
  assembler_.Open(t.sequence, t.time_s, t.cameras, now);
  const int64_t wall = WallNs();
  trigger_wall_[t.sequence] = wall;
  // Kept for a while after release: late observations come after it.
  constexpr int64_t kKeptTriggers = 1024;
  while (!trigger_wall_.empty() && trigger_wall_.begin()->first < t.sequence - kKeptTriggers) {
    trigger_wall_.erase(trigger_wall_.begin());
  }
  for (const NodeRegistry::Route& r : registry_.OnlineRoutes()) {
    const bool fire = registry_.HasCamera(r.node_id, t.primary);
    Queue(r.routing_id, TriggerMsg{t.sequence, t.time_s, wall, fire}, out);
  }
  ++in_flight_;
  stats_.CountTrigger(wall, scheduler_.next_sequence());
}

void Main::IoLoop() {
  int64_t next_heartbeat = 0;
  Outbox out;
  while (running_) {
    const int64_t now = MonotonicNs();
    std::vector<AssembledSet> released;
    std::optional<int64_t> trigger_due;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const std::vector<NodeRegistry::Route> routes = registry_.OnlineRoutes();
      for (auto& [node, control] : pending_control_) {
        for (const NodeRegistry::Route& r : routes) {
          if (!node.valid() || node == r.node_id) Queue(r.routing_id, control, &out);
        }
      }
      pending_control_.clear();
      if (pause_requested_ != scheduler_.paused()) {
        const bool pause = pause_requested_;
        if (std::optional<ControlMsg> c = scheduler_.SetPaused(pause, now)) {
          for (const NodeRegistry::Route& r : routes) Queue(r.routing_id, *c, &out);
        }
        stats_.SetPaused(pause);
        out.logs.emplace_back(spdlog::level::info,
                              pause ? "triggering paused" : "triggering resumed");
      }
      MarkSilentOffline(now, &out);
      if (now >= next_heartbeat) {
        for (const NodeRegistry::Route& r : registry_.OnlineRoutes()) {
          Queue(r.routing_id, HeartbeatMsg{now}, &out);
        }
        next_heartbeat = now + options_.heartbeat_ms * kNsPerMs;
      }
      const std::vector<CameraId> online = registry_.OnlineCameras();
      if (options_.trigger_mode == TriggerMode::kSequence) {
        if (std::optional<ScheduledTrigger> t = scheduler_.NextTrigger(now, online, in_flight_)) {
          Trigger(*t, now, &out);
        }
      } else if (std::optional<ControlMsg> start = scheduler_.FreeRunningStart(WallNs(), online)) {
        for (const NodeRegistry::Route& r : registry_.OnlineRoutes()) {
          Queue(r.routing_id, *start, &out);
        }
      }
      trigger_due = scheduler_.NextDueNs(online, in_flight_.load());
      released = assembler_.Poll(now);
      for (const AssembledSet& s : released) registry_.CountMissed(s);
      stats_.SetAssembler(assembler_.stats());
      if (zap_) stats_.SetRefusedKeys(zap_->refused());
    }
    Flush(&out);
    for (AssembledSet& s : released) {
      if (!process_queue_.Push(std::move(s))) {
        --in_flight_;     // the oldest waiting set was dropped:
        trigger_due = 0;  // look again at once, the bound may have let a trigger through
        std::lock_guard<std::mutex> lock(mutex_);
        stats_.CountProcessDrop();
      }
    }
    if (options_.num_frames > 0 && assembler_.last_released() >= options_.num_frames - 1 &&
        in_flight_ <= 0 && process_queue_.size() == 0) {
      finished_ = true;
    }

    int64_t wake = std::min(next_heartbeat, MonotonicNs() + kMaxPollWaitNs);
    if (trigger_due) wake = std::min(wake, *trigger_due);
    if (std::optional<int64_t> d = assembler_.NextDeadlineNs()) wake = std::min(wake, *d);
    // The wake-up time goes to a timerfd (ns resolution); zmq_poll's own timeout, ms, is
    // only the backstop. Events (a message, a frame set processed, a control from the
    // app) wake the poll before it.
    deadline_.Set(wake);
    zmq::pollitem_t items[4] = {{router_->handle(), 0, ZMQ_POLLIN, 0},
                                {nullptr, wakeup_.fd(), ZMQ_POLLIN, 0},
                                {nullptr, deadline_.fd(), ZMQ_POLLIN, 0},
                                {zap_ ? zap_->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, zap_ ? 4 : 3, std::chrono::milliseconds(kMaxPollWaitNs / kNsPerMs + 1));
    if (items[1].revents & ZMQ_POLLIN) wakeup_.Drain();
    if (items[2].revents & ZMQ_POLLIN) deadline_.Drain();
    if (zap_ && (items[3].revents & ZMQ_POLLIN)) zap_->HandleRequest();
    if (items[0].revents & ZMQ_POLLIN) {
      for (int i = 0; i < kMaxReceivesPerPoll; ++i) {
        zmq::message_t id;
        if (!router_->recv(id, zmq::recv_flags::dontwait)) break;
        const std::string routing_id = id.to_string();
        zmq::message_t payload;
        if (!id.more() || !router_->recv(payload, zmq::recv_flags::dontwait)) continue;
        if (payload.more()) {
          zmq::message_t rest;
          while (router_->recv(rest, zmq::recv_flags::dontwait) && rest.more()) {
          }
          {
            std::lock_guard<std::mutex> lock(mutex_);
            Reject(registry_.NodeOf(routing_id),
                   "multi-frame message (the protocol sends one frame per message)", &out);
          }
          Flush(&out);
          continue;
        }
        const char* user = nullptr;
        try {
          user = payload.gets("User-Id");
        } catch (const zmq::error_t&) {
          user = nullptr;
        }
        {
          std::lock_guard<std::mutex> lock(mutex_);
          HandleFrame(routing_id, payload.to_string_view(),
                      user ? std::string(user) : std::string(), &out);
        }
        Flush(&out);
      }
    }
  }
}

void Main::ProcessLoop() {
  while (true) {
    std::optional<AssembledSet> set = process_queue_.Pop(kProcessPopTimeout);
    if (!set) {
      if (!running_) break;
      continue;
    }
    if (has_next_processor_) {
      std::lock_guard<std::mutex> lock(next_processor_mutex_);
      processor_ = std::move(next_processor_);
      next_processor_ = nullptr;
      has_next_processor_ = false;
    }
    TrackedSet tracked;
    try {
      tracked = processor_(set->frame_set);
    } catch (const std::exception& e) {
      spdlog::error("main: frame set {}: processing failed: {}", set->frame_set.sequence, e.what());
    }
    if (sink_) sink_(*set, tracked);
    const int64_t done_wall = WallNs();
    const int64_t done_mono = MonotonicNs();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stats_.RecordOutput(done_wall, done_mono, set->last_sent_wall_ns);
      latest_.sequence = set->frame_set.sequence;
      latest_.time_s = set->frame_set.time_s;
      latest_.cameras.clear();
      for (const CameraObservations& c : set->frame_set.cameras)
        latest_.cameras.push_back(c.camera_id);
      latest_.markers = std::move(tracked.markers);
      latest_.bodies = std::move(tracked.bodies);
    }
    if (options_.trigger_mode == TriggerMode::kSequence) --in_flight_;
    if (options_.num_frames > 0 && set->frame_set.sequence >= options_.num_frames - 1)
      finished_ = true;
    wakeup_.Signal();
  }
}

MainStatus Main::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MainStatus s = stats_.Snapshot();
  s.recent_refusals = zap_ ? zap_->recent_refusals() : std::vector<std::string>{};
  s.nodes = registry_.Snapshot();
  return s;
}

LatestMarkers Main::latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

std::optional<ThumbnailMsg> Main::thumbnail(CameraId camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = thumbnails_.find(camera);
  if (it == thumbnails_.end()) return std::nullopt;
  return it->second;
}

int64_t Main::RequestGrab() {
  ControlMsg c;
  c.grab = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // Sequence triggers: the control leaves before the next trigger on the same socket,
    // so every node sees the same first frame. Free running: the nodes number frames by
    // the wall clock; a few frames ahead lets the request reach them all first.
    c.grab_from_sequence = options_.trigger_mode == TriggerMode::kSequence
                               ? scheduler_.next_sequence()
                               : latest_.sequence + kFreeRunningGrabLeadFrames;
    pending_control_.emplace_back(NodeId(), c);
  }
  wakeup_.Signal();
  return c.grab_from_sequence;
}

std::optional<ThumbnailMsg> Main::grab(CameraId camera) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = grabs_.find(camera);
  if (it == grabs_.end()) return std::nullopt;
  return it->second;
}

nlohmann::json ToJson(const MainStatus& s) {
  nlohmann::json j;
  j["running"] = s.running;
  j["paused"] = s.paused;
  j["endpoints"] = s.endpoints;
  j["triggers_sent"] = s.triggers_sent;
  j["frame_sets_processed"] = s.frame_sets_processed;
  j["frame_sets_per_s"] = s.fps;
  j["first_trigger_wall_ns"] = s.first_trigger_wall_ns;
  j["last_output_wall_ns"] = s.last_output_wall_ns;
  j["latency_p50_ms"] = s.latency_p50_ms;
  j["latency_p99_ms"] = s.latency_p99_ms;
  j["process_drops"] = s.process_drops;
  j["rejected_messages"] = s.rejected;
  j["rejected_unknown_peer"] = s.rejected_unknown_peer;
  j["refused_registrations"] = s.refused_registrations;
  j["refused_keys"] = s.refused_keys;
  j["recent_refusals"] = s.recent_refusals;
  j["last_reject"] = s.last_reject;
  j["assembler"] = {{"opened", s.assembler.opened},
                    {"complete", s.assembler.complete},
                    {"incomplete", s.assembler.incomplete},
                    {"forced", s.assembler.forced},
                    {"late", s.assembler.late},
                    {"duplicates", s.assembler.duplicates},
                    {"unexpected", s.assembler.unexpected},
                    {"deadline_ms", s.assembler.deadline_ns * 1e-6},
                    {"latest_arrival_ms", s.assembler.latest_arrival_ns * 1e-6}};
  j["nodes"] = nlohmann::json::array();
  for (const NodeState& n : s.nodes) {
    nlohmann::json nj;
    nj["node_id"] = n.node_id.value;
    nj["online"] = n.online;
    nj["user"] = n.user;
    nj["software_version"] = n.software_version;
    nj["calibration_hash"] = n.calibration_hash;
    nj["registrations"] = n.registrations;
    nj["messages"] = n.messages;
    nj["observations"] = n.observations;
    nj["rejected"] = n.rejected;
    nj["send_drops"] = n.send_drops;
    nj["last_seen_wall_ns"] = n.last_seen_wall_ns;
    nj["cameras"] = nlohmann::json::array();
    for (const CameraInfo& c : n.cameras) {
      nj["cameras"].push_back(
          {{"id", c.camera_id.value}, {"width", c.width}, {"height", c.height}});
    }
    nj["reported"] = {{"fps", n.last_status.fps},
                      {"drops", n.last_status.drops},
                      {"send_queue_depth", n.last_status.send_queue_depth},
                      {"trigger_queue_depth", n.last_status.trigger_queue_depth},
                      {"controls_applied", n.last_status.controls_applied},
                      {"control_refusal", n.last_status.control_refusal}};
    nj["offline_periods"] = nlohmann::json::array();
    for (const OfflinePeriod& p : n.offline_periods) {
      nj["offline_periods"].push_back({{"from_wall_ns", p.from_wall_ns},
                                       {"to_wall_ns", p.to_wall_ns},
                                       {"first_missed_sequence", p.first_missed_sequence},
                                       {"frame_sets_missed", p.frame_sets_missed}});
    }
    j["nodes"].push_back(nj);
  }
  return j;
}

}  // namespace ocelli
