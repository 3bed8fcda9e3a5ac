#include "ocelli/cluster/main_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace {
constexpr int64_t kMs = 1'000'000;
constexpr size_t kLatencyWindow = 1000;
constexpr size_t kMaxOfflinePeriods = 16;
constexpr uint64_t kRejectLogFirst = 20;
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
  return assembler.Validate();
}

Main::Main(const MainOptions& options, FrameSetProcessor processor, MarkerSink sink)
    : options_(options),
      processor_(std::move(processor)),
      sink_(std::move(sink)),
      context_(1),
      assembler_(options.assembler),
      // Never smaller than the frame sets allowed in flight: in sequence mode nothing is
      // dropped for want of room, the trigger waits instead.
      process_queue_(std::max<size_t>(options.process_queue,
                                      static_cast<size_t>(std::max(1, options.max_in_flight)))) {
  OCELLI_CHECK(processor_ != nullptr);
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
    counters_.running = true;
    counters_.endpoints = bound;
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
  router_.reset();
  zap_.reset();
  std::lock_guard<std::mutex> lock(mutex_);
  counters_.running = false;
}

bool Main::WaitFinished(double timeout_s) const {
  const int64_t until = MonotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
  while (!finished_ && MonotonicNs() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return finished_;
}

void Main::SendControl(NodeId node, ControlMsg control) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_control_.emplace_back(node, std::move(control));
  }
  wakeup_.Signal();
}

void Main::SendTo(const std::string& routing_id, MessageBody body) {
  Message m{NodeId(kMainNodeId), ++message_sequence_, WallNs(), std::move(body)};
  if (!SendToPeerNoWait(*router_, routing_id, Encode(m))) {
    auto it = node_of_routing_id_.find(routing_id);
    if (it != node_of_routing_id_.end()) ++nodes_[it->second].send_drops;
  }
}

std::vector<CameraId> Main::OnlineCameras() const {
  std::vector<CameraId> out;
  for (const auto& [id, n] : nodes_) {
    if (!n.online) continue;
    for (const CameraInfo& c : n.cameras) out.push_back(c.camera_id);
  }
  std::sort(out.begin(), out.end());
  return out;
}

void Main::Reject(const std::string& routing_id, NodeId known, const std::string& what) {
  // mutex_ held.
  ++counters_.rejected;
  counters_.last_reject = what;
  uint64_t n = counters_.rejected;
  if (known.valid()) {
    NodeState& node = nodes_[known.value];
    ++node.rejected;
    n = node.rejected;
  }
  if (n <= kRejectLogFirst || n % 1000 == 0) {
    spdlog::warn("main: rejected message ({} so far from this peer): {}", n, what);
  }
}

void Main::HandleRegister(const std::string& routing_id, const Message& m) {
  // mutex_ held.
  const auto& reg = std::get<RegisterMsg>(m.body);
  const std::string who = "node " + std::to_string(m.node_id.value);
  auto refuse = [&](const std::string& reason) {
    spdlog::error("main: refused registration of {}: {}", who, reason);
    SendTo(routing_id, RegisterAckMsg{false, reason, 0, 0});
  };
  if (m.node_id.value <= kMainNodeId) return refuse("node id must be >= 1");
  if (!options_.calibration_hash.empty() && !reg.calibration_hash.empty() &&
      reg.calibration_hash != options_.calibration_hash) {
    return refuse("calibration hash " + reg.calibration_hash + " differs from the main's " +
                  options_.calibration_hash + " (different rig files)");
  }
  for (const auto& [id, other] : nodes_) {
    if (id == m.node_id.value || !other.online) continue;
    for (const CameraInfo& c : other.cameras) {
      for (const CameraInfo& mine : reg.cameras) {
        if (c.camera_id == mine.camera_id) {
          return refuse("camera " + std::to_string(c.camera_id.value) +
                        " already belongs to online node " + std::to_string(id));
        }
      }
    }
  }
  // A restarted node arrives on a new connection: forget the old one.
  auto old = routing_id_of_node_.find(m.node_id.value);
  if (old != routing_id_of_node_.end() && old->second != routing_id) {
    node_of_routing_id_.erase(old->second);
  }
  routing_id_of_node_[m.node_id.value] = routing_id;
  node_of_routing_id_[routing_id] = m.node_id.value;
  NodeState& node = nodes_[m.node_id.value];
  const bool was_online = node.online;
  node.node_id = m.node_id;
  node.cameras = reg.cameras;
  node.software_version = reg.software_version;
  node.calibration_hash = reg.calibration_hash;
  node.registered_wall_ns = WallNs();
  node.last_seen_wall_ns = node.registered_wall_ns;
  ++node.registrations;
  node.online = true;
  if (!node.offline_periods.empty() && node.offline_periods.back().to_wall_ns == 0) {
    node.offline_periods.back().to_wall_ns = node.registered_wall_ns;
  }
  last_seen_mono_[m.node_id.value] = MonotonicNs();
  SendTo(routing_id, RegisterAckMsg{true, "", static_cast<uint32_t>(options_.heartbeat_ms),
                                    static_cast<uint32_t>(options_.offline_after_ms)});
  if (options_.trigger_mode == TriggerMode::kFreeRunning && free_running_started_) {
    ControlMsg start;
    start.command = ControlMsg::Command::kStart;
    start.start_wall_ns = free_start_wall_ns_;
    start.period_ns = static_cast<int64_t>(std::llround(1e9 / options_.rate_hz));
    SendTo(routing_id, start);
  }
  if (!was_online) {
    std::string cams;
    for (const CameraInfo& c : reg.cameras) {
      cams.push_back(' ');
      cams.append(std::to_string(c.camera_id.value));
    }
    spdlog::info("main: {} online (cameras{}; {}{})", who, cams, reg.software_version,
                 node.user.empty() ? "" : ", key " + node.user);
  }
}

void Main::HandleFrame(const std::string& routing_id, std::string_view bytes,
                       const std::string& user) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto known_it = node_of_routing_id_.find(routing_id);
  const NodeId known = known_it == node_of_routing_id_.end() ? NodeId() : NodeId(known_it->second);
  const std::string peer =
      known.valid() ? "node " + std::to_string(known.value)
                    : std::string("unregistered peer") + (user.empty() ? "" : " '" + user + "'");
  Result<Message> m = Decode(bytes, peer);
  if (!m.ok()) return Reject(routing_id, known, m.status().message());
  const int64_t now = MonotonicNs();
  if (std::holds_alternative<RegisterMsg>(m->body)) {
    HandleRegister(routing_id, *m);
    if (!user.empty() && nodes_.count(m->node_id.value)) nodes_[m->node_id.value].user = user;
    return;
  }
  if (!known.valid()) {
    // A node from before a restart of the main, or one we took for offline: ask it to
    // register again (at most every 200 ms per connection).
    ++counters_.rejected_unknown_peer;
    int64_t& last = reregister_sent_mono_[routing_id];
    if (now - last > 200 * kMs) {
      last = now;
      ControlMsg c;
      c.command = ControlMsg::Command::kReregister;
      SendTo(routing_id, c);
    }
    if (reregister_sent_mono_.size() > 1024) reregister_sent_mono_.clear();
    return;
  }
  if (m->node_id != known) {
    return Reject(routing_id, known,
                  peer + ": message claims to come from node " + std::to_string(m->node_id.value));
  }
  NodeState& node = nodes_[known.value];
  ++node.messages;
  node.last_seen_wall_ns = WallNs();
  last_seen_mono_[known.value] = now;
  switch (m->type()) {
    case MessageType::kHeartbeat:
      break;
    case MessageType::kObservations: {
      auto& obs = std::get<ObservationsMsg>(m->body);
      const CameraId camera = obs.observations.camera_id;
      const bool mine = std::any_of(node.cameras.begin(), node.cameras.end(),
                                    [&](const CameraInfo& c) { return c.camera_id == camera; });
      if (!mine) {
        return Reject(routing_id, known,
                      peer + ": observations for camera " + std::to_string(camera.value) +
                          ", which it did not register");
      }
      ++node.observations;
      std::vector<CameraId> online;
      const bool free = options_.trigger_mode == TriggerMode::kFreeRunning;
      if (free) online = OnlineCameras();
      assembler_.Add(std::move(obs.observations), obs.time_s, m->sent_wall_ns, now,
                     free ? &online : nullptr);
      break;
    }
    case MessageType::kStatus:
      node.last_status = std::get<StatusMsg>(m->body);
      break;
    case MessageType::kThumbnail: {
      auto& th = std::get<ThumbnailMsg>(m->body);
      thumbnails_[th.camera_id] = std::move(th);
      break;
    }
    default:
      Reject(routing_id, known, peer + ": nodes do not send " + MessageTypeName(m->type()));
  }
}

void Main::UpdateOnline(int64_t now) {
  // mutex_ held.
  for (auto& [id, node] : nodes_) {
    if (!node.online) continue;
    const int64_t silent = now - last_seen_mono_[id];
    if (silent <= options_.offline_after_ms * kMs) continue;
    node.online = false;
    OfflinePeriod gap;
    gap.from_wall_ns = WallNs();
    gap.first_missed_sequence = next_sequence_;
    node.offline_periods.push_back(gap);
    if (node.offline_periods.size() > kMaxOfflinePeriods) {
      node.offline_periods.erase(node.offline_periods.begin());
    }
    for (const CameraInfo& c : node.cameras) assembler_.ForgetCamera(c.camera_id);
    auto r = routing_id_of_node_.find(id);
    if (r != routing_id_of_node_.end()) {
      node_of_routing_id_.erase(r->second);
      routing_id_of_node_.erase(r);
    }
    spdlog::warn("main: node {} offline (silent for {} ms); its cameras count as not visible", id,
                 silent / kMs);
  }
}

void Main::SendTrigger(int64_t now) {
  // mutex_ held.
  const std::vector<CameraId> cameras = OnlineCameras();
  const int64_t sequence = next_sequence_++;
  const double time_s = options_.start_time_s + sequence * options_.frame_period_s;
  assembler_.Open(sequence, time_s, cameras, now);
  CameraId primary = options_.primary_camera;
  if (!std::binary_search(cameras.begin(), cameras.end(), primary)) primary = cameras.front();
  const int64_t wall = WallNs();
  for (const auto& [id, node] : nodes_) {
    if (!node.online) continue;
    auto r = routing_id_of_node_.find(id);
    if (r == routing_id_of_node_.end()) continue;
    const bool fire = std::any_of(node.cameras.begin(), node.cameras.end(),
                                  [&](const CameraInfo& c) { return c.camera_id == primary; });
    SendTo(r->second, TriggerMsg{sequence, time_s, wall, fire});
  }
  ++in_flight_;
  if (counters_.triggers_sent == 0) counters_.first_trigger_wall_ns = wall;
  ++counters_.triggers_sent;
  counters_.next_sequence = next_sequence_;
}

void Main::IoLoop() {
  int64_t next_heartbeat = 0;
  const int64_t trigger_period =
      options_.rate_hz > 0 ? static_cast<int64_t>(std::llround(1e9 / options_.rate_hz)) : 0;
  while (running_) {
    const int64_t now = MonotonicNs();
    std::vector<AssembledSet> released;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [node, control] : pending_control_) {
        for (const auto& [id, r] : routing_id_of_node_) {
          if (!node.valid() || node.value == id) SendTo(r, control);
        }
      }
      pending_control_.clear();
      UpdateOnline(now);
      if (now >= next_heartbeat) {
        for (const auto& [id, r] : routing_id_of_node_) {
          if (nodes_[id].online) SendTo(r, HeartbeatMsg{now});
        }
        next_heartbeat = now + options_.heartbeat_ms * kMs;
      }
      const std::vector<CameraId> online = OnlineCameras();
      bool ready = !online.empty();
      if (!triggering_started_) {  // wait_for_cameras only holds back the first trigger
        for (CameraId c : options_.wait_for_cameras) {
          if (!std::binary_search(online.begin(), online.end(), c)) ready = false;
        }
        triggering_started_ = ready;
      }
      if (options_.trigger_mode == TriggerMode::kSequence) {
        const bool more = options_.num_frames == 0 || next_sequence_ < options_.num_frames;
        if (ready && more && in_flight_ < options_.max_in_flight && now >= next_trigger_ns_) {
          SendTrigger(now);
          // Keep the rate without bursts after a stall.
          next_trigger_ns_ =
              trigger_period > 0 ? std::max(next_trigger_ns_ + trigger_period, now) : now;
        }
      } else if (ready && !free_running_started_) {
        free_running_started_ = true;
        free_start_wall_ns_ = WallNs() + 100 * kMs;
        ControlMsg start;
        start.command = ControlMsg::Command::kStart;
        start.start_wall_ns = free_start_wall_ns_;
        start.period_ns = trigger_period;
        for (const auto& [id, r] : routing_id_of_node_) SendTo(r, start);
      }
      released = assembler_.Poll(now);
      for (const AssembledSet& s : released) {
        for (auto& [id, node] : nodes_) {
          if (node.online || node.offline_periods.empty()) continue;
          const bool missed =
              std::any_of(node.cameras.begin(), node.cameras.end(), [&](const CameraInfo& ci) {
                return std::binary_search(s.missing.begin(), s.missing.end(), ci.camera_id) ||
                       std::none_of(s.frame_set.cameras.begin(), s.frame_set.cameras.end(),
                                    [&](const CameraObservations& o) {
                                      return o.camera_id == ci.camera_id;
                                    });
              });
          if (missed) ++node.offline_periods.back().frame_sets_missed;
        }
      }
      counters_.assembler = assembler_.stats();
      if (zap_) {
        counters_.refused_keys = zap_->refused();
      }
    }
    for (AssembledSet& s : released) {
      if (!process_queue_.Push(std::move(s))) {
        --in_flight_;  // the oldest waiting set was dropped
        std::lock_guard<std::mutex> lock(mutex_);
        ++counters_.process_drops;
      }
    }
    if (options_.num_frames > 0 && assembler_.last_released() >= options_.num_frames - 1 &&
        in_flight_ <= 0 && process_queue_.size() == 0) {
      finished_ = true;
    }

    int64_t wake = next_heartbeat;
    if (options_.trigger_mode == TriggerMode::kSequence) wake = std::min(wake, next_trigger_ns_);
    if (std::optional<int64_t> d = assembler_.NextDeadlineNs()) wake = std::min(wake, *d);
    const int64_t wait_ns = std::clamp<int64_t>(wake - MonotonicNs(), 0, 20 * kMs);
    zmq::pollitem_t items[3] = {{router_->handle(), 0, ZMQ_POLLIN, 0},
                                {nullptr, wakeup_.fd(), ZMQ_POLLIN, 0},
                                {zap_ ? zap_->socket().handle() : nullptr, 0, ZMQ_POLLIN, 0}};
    // zmq_poll has ms resolution; sub-ms waits poll without blocking.
    zmq::poll(items, zap_ ? 3 : 2, std::chrono::milliseconds(wait_ns / kMs));
    if (items[1].revents & ZMQ_POLLIN) wakeup_.Drain();
    if (zap_ && (items[2].revents & ZMQ_POLLIN)) zap_->HandleRequest();
    if (items[0].revents & ZMQ_POLLIN) {
      for (int i = 0; i < 1000; ++i) {
        zmq::message_t id;
        if (!router_->recv(id, zmq::recv_flags::dontwait)) break;
        const std::string routing_id = id.to_string();
        zmq::message_t payload;
        if (!id.more() || !router_->recv(payload, zmq::recv_flags::dontwait)) continue;
        if (payload.more()) {
          zmq::message_t rest;
          while (router_->recv(rest, zmq::recv_flags::dontwait) && rest.more()) {
          }
          std::lock_guard<std::mutex> lock(mutex_);
          auto k = node_of_routing_id_.find(routing_id);
          Reject(routing_id, k == node_of_routing_id_.end() ? NodeId() : NodeId(k->second),
                 "multi-frame message (the protocol sends one frame per message)");
          continue;
        }
        const char* user = nullptr;
        try {
          user = payload.gets("User-Id");
        } catch (const zmq::error_t&) {
          user = nullptr;
        }
        HandleFrame(routing_id, payload.to_string_view(), user ? std::string(user) : std::string());
      }
    }
  }
}

void Main::ProcessLoop() {
  while (true) {
    std::optional<AssembledSet> set = process_queue_.Pop(std::chrono::milliseconds(50));
    if (!set) {
      if (!running_) break;
      continue;
    }
    std::vector<Marker3d> markers;
    try {
      markers = processor_(set->frame_set);
    } catch (const std::exception& e) {
      spdlog::error("main: frame set {}: processing failed: {}", set->frame_set.sequence, e.what());
    }
    if (sink_) sink_(*set, markers);
    const int64_t done_wall = WallNs();
    const int64_t done_mono = MonotonicNs();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.frame_sets_processed;
      counters_.last_output_wall_ns = done_wall;
      if (set->last_sent_wall_ns > 0) {
        const double ms = (done_wall - set->last_sent_wall_ns) * 1e-6;
        if (latencies_ms_.size() < kLatencyWindow) {
          latencies_ms_.push_back(ms);
        } else {
          latencies_ms_[latency_next_] = ms;
          latency_next_ = (latency_next_ + 1) % kLatencyWindow;
        }
      }
      processed_times_ns_.push_back(done_mono);
      while (!processed_times_ns_.empty() &&
             done_mono - processed_times_ns_.front() > 1'000'000'000) {
        processed_times_ns_.erase(processed_times_ns_.begin());
      }
      latest_.sequence = set->frame_set.sequence;
      latest_.time_s = set->frame_set.time_s;
      latest_.cameras.clear();
      for (const CameraObservations& c : set->frame_set.cameras)
        latest_.cameras.push_back(c.camera_id);
      latest_.markers = std::move(markers);
    }
    if (options_.trigger_mode == TriggerMode::kSequence) --in_flight_;
    if (options_.num_frames > 0 && set->frame_set.sequence >= options_.num_frames - 1)
      finished_ = true;
    wakeup_.Signal();
  }
}

MainStatus Main::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MainStatus s = counters_;
  s.recent_refusals = zap_ ? zap_->recent_refusals() : std::vector<std::string>{};
  s.process_drops = counters_.process_drops;
  s.fps = static_cast<double>(processed_times_ns_.size());
  if (!latencies_ms_.empty()) {
    std::vector<double> v = latencies_ms_;
    auto pct = [&](double p) {
      const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    s.latency_p50_ms = pct(0.50);
    s.latency_p99_ms = pct(0.99);
  }
  for (const auto& [id, n] : nodes_) s.nodes.push_back(n);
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

nlohmann::json ToJson(const MainStatus& s) {
  nlohmann::json j;
  j["running"] = s.running;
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
  j["refused_keys"] = s.refused_keys;
  j["recent_refusals"] = s.recent_refusals;
  j["last_reject"] = s.last_reject;
  j["assembler"] = {{"opened", s.assembler.opened},
                    {"complete", s.assembler.complete},
                    {"incomplete", s.assembler.incomplete},
                    {"forced", s.assembler.forced},
                    {"late", s.assembler.late},
                    {"duplicates", s.assembler.duplicates},
                    {"unexpected", s.assembler.unexpected}};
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
