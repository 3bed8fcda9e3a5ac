#include "ocelli/cluster/node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace {
constexpr int64_t kMs = 1'000'000;
}

std::string NodeOptions::Validate() const {
  if (!node_id.valid() || node_id.value <= kMainNodeId) return "node_id must be >= 1";
  if (main_endpoint.empty()) return "main endpoint is empty";
  if (!insecure && (keys.secret_z85.empty() || main_public_key.empty())) {
    return "CURVE needs the node's key pair and the main's public key (or --insecure on loopback)";
  }
  if (heartbeat_ms <= 0 || main_timeout_ms <= heartbeat_ms || register_retry_ms <= 0) {
    return "heartbeat_ms must be > 0 and main_timeout_ms > heartbeat_ms";
  }
  if (trigger_queue == 0 || send_queue == 0) return "queue sizes must be > 0";
  if (thumbnail_interval_ms < 0 || thumbnail_max_side_px <= 0) return "bad thumbnail options";
  return "";
}

Node::Node(const NodeOptions& options, std::unique_ptr<NodeCameras> cameras)
    : options_(options),
      cameras_(std::move(cameras)),
      context_(1),
      triggers_(options.trigger_queue),
      outgoing_(options.send_queue) {
  OCELLI_CHECK(cameras_ != nullptr);
  camera_info_ = cameras_->cameras();
}

Node::~Node() { Stop(); }

void Node::WarmUpImageCodecs() {
  // OpenCV builds its table of image codecs on first use, a function-local static. Done
  // here, on the thread that starts the node and before its threads exist, the first
  // thumbnail or grab does not pay for it, and the table's construction happens before
  // every worker's use (the node's threads, and those of other nodes in one process,
  // which is how ThreadSanitizer, blind to the static's guard inside uninstrumented
  // OpenCV, also sees it).
  static std::once_flag once;
  std::call_once(once, [] {
    const cv::Mat pixel(1, 1, CV_8UC1, cv::Scalar(0));
    std::vector<uchar> bytes;
    (void)cv::imencode(".png", pixel, bytes);
    (void)cv::imencode(".jpg", pixel, bytes);
  });
}

Status Node::Start() {
  const std::string error = options_.Validate();
  if (!error.empty())
    return Status::InvalidArgument("node " + std::to_string(options_.node_id.value) + ": " + error);
  Status s = CheckEndpointSecurity(options_.main_endpoint, options_.insecure);
  if (!s.ok()) return s;
  if (camera_info_.empty()) return Status::InvalidArgument("node has no cameras");
  socket_ = std::make_unique<zmq::socket_t>(context_, zmq::socket_type::dealer);
  ApplyTransportOptions(*socket_, options_.transport);
  // Queue only on a live connection: while the main is away, sends fail fast (counted)
  // instead of piling up stale observations for the next main.
  socket_->set(zmq::sockopt::immediate, 1);
  if (!options_.insecure) MakeCurveClient(*socket_, options_.keys, options_.main_public_key);
  try {
    socket_->connect(options_.main_endpoint);
  } catch (const zmq::error_t& e) {
    return Status::InvalidArgument("cannot connect to '" + options_.main_endpoint +
                                   "': " + e.what());
  }
  // Before registering: a main triggers a node as soon as it is registered, and frames
  // that wait for one-time set-up miss the assembler's deadline.
  cameras_->Prepare();
  WarmUpImageCodecs();
  running_ = true;
  io_thread_ = std::thread([this] { IoLoop(); });
  worker_thread_ = std::thread([this] { WorkerLoop(); });
  spdlog::info("node {}: {} camera(s), main {} ({})", options_.node_id.value, camera_info_.size(),
               options_.main_endpoint, options_.insecure ? "PLAINTEXT" : "CURVE");
  return Status::Ok();
}

void Node::Stop() {
  if (!running_.exchange(false)) return;
  triggers_.Close();
  wakeup_.Signal();
  if (worker_thread_.joinable()) worker_thread_.join();
  if (io_thread_.joinable()) io_thread_.join();
  socket_.reset();
}

NodeCounters Node::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  NodeCounters c = counters_;
  c.trigger_drops = triggers_.drops();
  c.send_drops += outgoing_.drops();
  c.registered = registered_.load();
  return c;
}

void Node::SendMessage(MessageBody body) {
  Message m{options_.node_id, ++message_sequence_, WallNs(), std::move(body)};
  SendNoWait(*socket_, Encode(m));
}

std::string Node::EncodeFromWorker(MessageBody body) {
  Message m{options_.node_id, ++message_sequence_, WallNs(), std::move(body)};
  return Encode(m);
}

void Node::IoLoop() {
  int64_t next_register = 0;
  int64_t next_heartbeat = 0;
  int64_t next_status = 0;
  int64_t last_heard = 0;
  int64_t last_status_ns = MonotonicNs();
  uint64_t last_status_frames = 0;
  while (running_) {
    int64_t now = MonotonicNs();
    if (registered_ && now - last_heard > options_.main_timeout_ms * kMs) {
      registered_ = false;
      spdlog::warn("node {}: main silent for {} ms, registering again", options_.node_id.value,
                   (now - last_heard) / kMs);
      next_register = now;
    }
    if (main_ended_) {  // nothing more to say to a main that has ended
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (!registered_ && now >= next_register) {
      RegisterMsg reg{camera_info_, options_.software_version, options_.calibration_hash};
      SendMessage(reg);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ++counters_.register_attempts;
      }
      // A main that ended is awaited at a calmer pace than one that went briefly silent.
      next_register =
          now + (waiting_for_main_ ? kWaitingForMainRegisterMs : options_.register_retry_ms) * kMs;
    }
    if (registered_ && now >= next_heartbeat) {
      SendMessage(HeartbeatMsg{now});
      next_heartbeat = now + options_.heartbeat_ms * kMs;
    }
    if (registered_ && now >= next_status) {
      StatusMsg st;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const double dt = (now - last_status_ns) * 1e-9;
        st.fps = dt > 0 ? (counters_.frames - last_status_frames) / dt : 0;
        last_status_frames = counters_.frames;
        st.drops = counters_.send_drops + outgoing_.drops() + triggers_.drops();
        st.controls_applied = counters_.controls_applied;
        st.control_refusal = counters_.last_control_refusal.substr(0, 4096);
      }
      last_status_ns = now;
      st.send_queue_depth = static_cast<uint32_t>(outgoing_.size());
      st.trigger_queue_depth = static_cast<uint32_t>(triggers_.size());
      for (const CameraInfo& c : camera_info_) {
        CameraStatusMsg cs;
        cs.camera_id = c.camera_id;
        cs.fps = st.fps;
        cs.queue_depth = st.trigger_queue_depth;
        std::lock_guard<std::mutex> lock(mutex_);
        cs.frames = counters_.frames;
        st.cameras.push_back(cs);
      }
      SendMessage(st);
      next_status = now + options_.status_interval_ms * kMs;
    }
    // Hand the worker's messages to ZeroMQ.
    while (std::optional<std::string> out = outgoing_.TryPop()) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!registered_) {
        ++counters_.unregistered_drops;
      } else if (SendNoWait(*socket_, *out)) {
        ++counters_.sent;
      } else {
        ++counters_.send_drops;
      }
    }
    int64_t wake = registered_ ? std::min(next_heartbeat, next_status) : next_register;
    const int timeout_ms = static_cast<int>(std::clamp<int64_t>((wake - now) / kMs, 0, 50));
    zmq::pollitem_t items[] = {{socket_->handle(), 0, ZMQ_POLLIN, 0},
                               {nullptr, wakeup_.fd(), ZMQ_POLLIN, 0}};
    zmq::poll(items, 2, std::chrono::milliseconds(timeout_ms));
    if (items[1].revents & ZMQ_POLLIN) wakeup_.Drain();
    if (items[0].revents & ZMQ_POLLIN) {
      for (int i = 0; i < 1000; ++i) {
        zmq::message_t frame;
        if (!socket_->recv(frame, zmq::recv_flags::dontwait)) break;
        if (frame.more()) {  // the protocol is one frame per message: skip the rest
          zmq::message_t rest;
          while (frame.more() && socket_->recv(rest, zmq::recv_flags::dontwait) && rest.more()) {
          }
          std::lock_guard<std::mutex> lock(mutex_);
          ++counters_.rejected;
          continue;
        }
        Result<Message> m = Decode(frame.to_string_view(), "main");
        if (!m.ok()) {
          spdlog::warn("node {}: rejected: {}", options_.node_id.value, m.status().message());
          std::lock_guard<std::mutex> lock(mutex_);
          ++counters_.rejected;
          continue;
        }
        last_heard = MonotonicNs();
        if (std::holds_alternative<RegisterAckMsg>(m->body)) {
          const auto& ack = std::get<RegisterAckMsg>(m->body);
          if (ack.accepted) {
            waiting_for_main_ = false;
            if (!registered_) {
              spdlog::info("node {}: registered with the main", options_.node_id.value);
              std::lock_guard<std::mutex> lock(mutex_);
              ++counters_.registrations;
              counters_.last_refusal.clear();
            }
            registered_ = true;
            next_heartbeat = 0;
            next_status = 0;
          } else {
            spdlog::error("node {}: the main refused registration: {}", options_.node_id.value,
                          ack.reason);
            std::lock_guard<std::mutex> lock(mutex_);
            counters_.last_refusal = ack.reason;
            next_register = MonotonicNs() + 1000 * kMs;
          }
          continue;
        }
        HandleMessage(*m);
        if (!registered_) next_register = std::min(next_register, MonotonicNs());
      }
    }
  }
}

void Node::HandleMessage(const Message& message) {
  if (const auto* t = std::get_if<TriggerMsg>(&message.body)) {
    if (!registered_) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.triggers;
    }
    triggers_.Push(*t);
  } else if (const auto* c = std::get_if<ControlMsg>(&message.body)) {
    switch (c->command) {
      case ControlMsg::Command::kReregister:
        registered_ = false;
        break;
      case ControlMsg::Command::kShutdown:
        registered_ = false;
        free_period_ns_ = 0;
        if (options_.exit_when_main_ends) {
          spdlog::info("node {}: the main ended its run; exiting", options_.node_id.value);
          main_ended_ = true;
        } else {
          spdlog::info("node {}: the main ended its run; waiting for the next one",
                       options_.node_id.value);
          waiting_for_main_ = true;
        }
        break;
      case ControlMsg::Command::kStart:
        if (c->period_ns > 0) {
          free_start_wall_ns_ = c->start_wall_ns;
          free_period_ns_ = c->period_ns;
        }
        break;
      case ControlMsg::Command::kStop:
        free_period_ns_ = 0;
        break;
      case ControlMsg::Command::kNone:
        break;
    }
    if (c->grab) grab_from_sequence_ = c->grab_from_sequence;
    if (!c->parameters.empty() || !c->camera_settings.empty()) {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_controls_.push_back(*c);
    }
  }
  // Heartbeats only prove the main is alive (last_heard); other types are not for nodes.
}

void Node::ApplyPendingControls() {
  std::vector<ControlMsg> controls;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    controls.swap(pending_controls_);
  }
  for (const ControlMsg& c : controls) {
    for (const auto& [k, v] : c.parameters)
      spdlog::info("node {}: parameter {} = {}", options_.node_id.value, k, v);
    const std::vector<std::string> refused =
        cameras_->ApplyControl(c.parameters, c.camera_settings);
    std::string joined;
    for (const std::string& r : refused) {
      spdlog::warn("node {}: control refused: {}", options_.node_id.value, r);
      joined += (joined.empty() ? "" : "; ") + r;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++counters_.controls_applied;
    counters_.last_control_refusal = joined;
  }
}

void Node::SendGrabs(int64_t sequence, const std::vector<std::pair<CameraId, cv::Mat>>& images) {
  std::string refused;
  for (const CameraInfo& c : cameras_->cameras()) {
    const cv::Mat* image = nullptr;
    for (const auto& [camera, im] : images)
      if (camera == c.camera_id && !im.empty()) image = &im;
    if (!image) {
      refused += (refused.empty() ? "" : "; ") + std::string("grab: camera ") +
                 std::to_string(c.camera_id.value) + " has no image of frame " +
                 std::to_string(sequence);
      continue;
    }
    // Lossless where it fits a message; a fine JPEG (corners move < 0.01 px) otherwise.
    std::vector<uchar> bytes;
    ThumbnailMsg::Format format = ThumbnailMsg::Format::kPng;
    bool ok = cv::imencode(".png", *image, bytes, {cv::IMWRITE_PNG_COMPRESSION, 3});
    for (int quality : {95, 85}) {
      if (ok && bytes.size() <= kMaxThumbnailBytes) break;
      format = ThumbnailMsg::Format::kJpeg;
      ok = cv::imencode(".jpg", *image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality});
    }
    if (!ok || bytes.size() > kMaxThumbnailBytes) {
      refused += (refused.empty() ? "" : "; ") + std::string("grab: camera ") +
                 std::to_string(c.camera_id.value) + " image does not fit a message";
      continue;
    }
    ThumbnailMsg th{c.camera_id, sequence,    format,
                    image->cols, image->rows, std::string(bytes.begin(), bytes.end()),
                    true};
    outgoing_.Push(EncodeFromWorker(std::move(th)));
  }
  if (!refused.empty()) {
    spdlog::warn("node {}: {}", options_.node_id.value, refused);
    std::lock_guard<std::mutex> lock(mutex_);
    counters_.last_control_refusal = refused;
  }
}

void Node::WorkerLoop() {
  const int64_t num_frames = cameras_->num_frames();
  int64_t last_free_frame = -1;
  while (running_) {
    TriggerMsg trigger;
    const int64_t period = free_period_ns_.load();
    if (period > 0) {
      // Free-running: frame k is exposed at start + k * period (wall clock, shared by
      // all nodes through the main's START); the main assembles by that index.
      const int64_t start = free_start_wall_ns_.load();
      const int64_t now = WallNs();
      int64_t k = now < start ? 0 : (now - start + period - 1) / period;
      if (k <= last_free_frame) k = last_free_frame + 1;
      const int64_t at = start + k * period;
      if (at > now) {
        std::this_thread::sleep_for(
            std::chrono::nanoseconds(std::min<int64_t>(at - now, 50 * kMs)));
        if (WallNs() < at) continue;
      }
      if (last_free_frame >= 0 && k > last_free_frame + 1) {
        std::lock_guard<std::mutex> lock(mutex_);
        counters_.free_running_skipped += k - last_free_frame - 1;
      }
      last_free_frame = k;
      trigger.sequence = k;
      trigger.time_s = k * period * 1e-9;
    } else {
      std::optional<TriggerMsg> t = triggers_.Pop(std::chrono::milliseconds(50));
      if (!t) continue;
      trigger = *t;
    }
    if (num_frames >= 0 && trigger.sequence >= num_frames) continue;
    const int64_t now = MonotonicNs();
    const bool want_thumbnails = options_.thumbnail_interval_ms > 0 &&
                                 now - last_thumbnail_ns_ >= options_.thumbnail_interval_ms * kMs;
    int64_t grab_from = grab_from_sequence_.load();
    const bool grab = grab_from >= 0 && trigger.sequence >= grab_from;
    ApplyPendingControls();
    NodeCameras::Output out =
        cameras_->Process(trigger.sequence, trigger.time_s, want_thumbnails || grab);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counters_.frames;
    }
    for (ObservationsMsg& o : out.observations) {
      outgoing_.Push(EncodeFromWorker(std::move(o)));
    }
    if (grab) {
      // Only this request is done: a newer one that came meanwhile stays pending.
      grab_from_sequence_.compare_exchange_strong(grab_from, -1);
      SendGrabs(trigger.sequence, out.images);
    }
    if (want_thumbnails) {
      last_thumbnail_ns_ = now;
      for (const auto& [camera, image] : out.images) {
        if (image.empty()) continue;
        const double scale = std::min(
            1.0, double(options_.thumbnail_max_side_px) / std::max(image.cols, image.rows));
        cv::Mat small;
        cv::resize(image, small, cv::Size(), scale, scale, cv::INTER_AREA);
        std::vector<uchar> jpeg;
        if (!cv::imencode(".jpg", small, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80})) continue;
        ThumbnailMsg th{camera,     trigger.sequence, ThumbnailMsg::Format::kJpeg,
                        small.cols, small.rows,       std::string(jpeg.begin(), jpeg.end())};
        outgoing_.Push(EncodeFromWorker(std::move(th)));
      }
    }
    wakeup_.Signal();
  }
}

}  // namespace ocelli
