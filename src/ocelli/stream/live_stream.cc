#include "ocelli/stream/live_stream.h"

#include <lo/lo.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <future>
#include <mutex>
#include <set>
#include <thread>
#include <zmq.hpp>

#include "ocelli/util/bounded_queue.h"
#include "ocelli/util/log_limiter.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

// A UDP datagram that needs no IP fragmentation on a usual network (MTU 1500 minus
// headers); an OSC bundle bigger than this is split into several, each whole messages.
constexpr size_t kOscBundleBytes = 1400;
constexpr auto kIdleWait = std::chrono::milliseconds(2);

bool SplitHostPort(const std::string& target, std::string* host, std::string* port) {
  const size_t colon = target.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= target.size()) return false;
  *host = target.substr(0, colon);
  if (host->size() > 2 && host->front() == '[' && host->back() == ']')
    *host = host->substr(1, host->size() - 2);
  *port = target.substr(colon + 1);
  for (char c : *port)
    if (c < '0' || c > '9') return false;
  const long p = std::stol(*port);
  return p > 0 && p < 65536;
}

lo_message ToLo(const OscMessage& m) {
  lo_message out = lo_message_new();
  for (const OscArg& a : m.args) {
    switch (a.type) {
      case 'i':
        lo_message_add_int32(out, a.i);
        break;
      case 'f':
        lo_message_add_float(out, a.f);
        break;
      default:
        lo_message_add_string(out, a.s.c_str());
        break;
    }
  }
  return out;
}

// Connected subscribers of one PUB socket, from its monitor's events: each accepted TCP
// connection (by its file descriptor) until it is closed. A CURVE peer that is refused
// counts only for the moment of its handshake.
class SubscriberCount {
 public:
  SubscriberCount(zmq::context_t& context, zmq::socket_t& socket, const std::string& name)
      : monitor_(context, zmq::socket_type::pair) {
    const std::string endpoint = "inproc://ocelli-stream-monitor-" + name;
    zmq_socket_monitor(socket.handle(), endpoint.c_str(),
                       ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED);
    monitor_.connect(endpoint);
  }
  void Poll() {
    while (true) {
      zmq::message_t event, address;
      if (!monitor_.recv(event, zmq::recv_flags::dontwait)) return;
      if (event.more()) (void)monitor_.recv(address, zmq::recv_flags::dontwait);
      if (event.size() < 6) continue;
      uint16_t id = 0;
      uint32_t fd = 0;
      std::memcpy(&id, event.data(), 2);
      std::memcpy(&fd, static_cast<const char*>(event.data()) + 2, 4);
      if (id == ZMQ_EVENT_ACCEPTED) connected_.insert(fd);
      if (id == ZMQ_EVENT_DISCONNECTED) connected_.erase(fd);
    }
  }
  int count() const { return static_cast<int>(connected_.size()); }

 private:
  zmq::socket_t monitor_;
  std::set<uint32_t> connected_;
};

}  // namespace

std::string LiveStreamOptions::Validate() const {
  for (const std::string* e : {&protobuf_endpoint, &json_endpoint}) {
    if (e->empty()) continue;
    if (Status s = CheckEndpointSecurity(*e, insecure); !s.ok()) return *e + ": " + s.message();
  }
  if (!protobuf_endpoint.empty() && protobuf_endpoint == json_endpoint)
    return "the protobuf and the JSON stream need endpoints of their own";
  if (!osc_target.empty()) {
    std::string host, port;
    if (!SplitHostPort(osc_target, &host, &port))
      return "osc: '" + osc_target + "' is not HOST:PORT (a port 1..65535)";
  }
  if (queue_frames < 1 || queue_frames > 100'000) return "queue_frames: must be 1..100000";
  if (send_hwm < 1 || send_hwm > 1'000'000) return "send_hwm: must be 1..1000000";
  if (!insecure && (protobuf_endpoint.size() + json_endpoint.size()) > 0 && keys.secret_z85.empty())
    return "a CURVE stream needs the main's key pair (or insecure on loopback)";
  return "";
}

struct LiveStream::Impl {
  LiveStreamOptions options;
  BoundedQueue<StreamFrameData> queue;
  std::thread thread;
  std::atomic<bool> running{true};
  std::atomic<uint64_t> published{0}, osc_errors{0}, refused{0};
  std::atomic<int> subscribers{0};
  mutable std::mutex mutex;
  std::vector<std::string> endpoints;
  LogLimiter osc_log;

  explicit Impl(const LiveStreamOptions& o) : options(o), queue(o.queue_frames) {}

  void Run(std::promise<Status> started) {
    zmq::context_t context(1);
    std::unique_ptr<ZapHandler> zap;
    if (!options.insecure) zap = std::make_unique<ZapHandler>(context, options.allowed_subscribers);
    struct Endpoint {
      zmq::socket_t socket;
      std::unique_ptr<SubscriberCount> subscribers;
      bool json = false;
    };
    std::vector<Endpoint> pubs;
    std::vector<std::string> bound;
    lo_address osc = nullptr;
    try {
      for (const auto& [endpoint, json] :
           {std::pair{options.protobuf_endpoint, false}, std::pair{options.json_endpoint, true}}) {
        if (endpoint.empty()) continue;
        Endpoint e{zmq::socket_t(context, zmq::socket_type::pub), nullptr, json};
        e.socket.set(zmq::sockopt::sndhwm, options.send_hwm);
        e.socket.set(zmq::sockopt::linger, 100);
        if (!options.insecure) MakeCurveServer(e.socket, options.keys);
        e.subscribers = std::make_unique<SubscriberCount>(
            context, e.socket,
            std::to_string(pubs.size()) + "-" + std::to_string(reinterpret_cast<uintptr_t>(this)));
        std::string ep = endpoint;
        // A port of 0 means any free one, as ZeroMQ's `*` does.
        if (ep.size() > 2 && ep.compare(ep.size() - 2, 2, ":0") == 0)
          ep.replace(ep.size() - 1, 1, "*");
        try {
          e.socket.bind(ep);
        } catch (const zmq::error_t& err) {
          started.set_value(Status::InvalidArgument("stream endpoint " + endpoint +
                                                    ": cannot bind: " + err.what()));
          return;
        }
        bound.push_back(e.socket.get(zmq::sockopt::last_endpoint));
        pubs.push_back(std::move(e));
      }
    } catch (const zmq::error_t& err) {
      started.set_value(Status::Internal(std::string("stream: ") + err.what()));
      return;
    }
    if (!options.osc_target.empty()) {
      std::string host, port;
      SplitHostPort(options.osc_target, &host, &port);
      osc = lo_address_new(host.c_str(), port.c_str());
      if (osc == nullptr) {
        started.set_value(
            Status::InvalidArgument("osc: cannot resolve '" + options.osc_target + "'"));
        return;
      }
      bound.push_back("osc.udp://" + options.osc_target);
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      endpoints = bound;
    }
    started.set_value(Status::Ok());

    int64_t drain_until = 0;
    while (true) {
      if (zap) {
        while (true) {
          zmq::pollitem_t item{zap->socket().handle(), 0, ZMQ_POLLIN, 0};
          if (zmq::poll(&item, 1, std::chrono::milliseconds(0)) <= 0) break;
          zap->HandleRequest();
        }
        refused = zap->refused();
      }
      int count = 0;
      for (Endpoint& e : pubs) {
        e.subscribers->Poll();
        count += e.subscribers->count();
      }
      subscribers = count;
      if (!running && drain_until == 0) drain_until = MonotonicNs() + 100'000'000;
      std::optional<StreamFrameData> frame = queue.Pop(kIdleWait);
      if (!frame) {
        if (!running) break;
        continue;
      }
      if (drain_until != 0 && MonotonicNs() > drain_until) break;
      frame->dropped_before = queue.drops();
      for (Endpoint& e : pubs) {
        const std::string bytes = e.json ? EncodeStreamJson(*frame) : EncodeStreamProtobuf(*frame);
        // PUB never blocks: past the high-water mark a subscriber just loses this one.
        (void)e.socket.send(zmq::buffer(bytes), zmq::send_flags::dontwait);
      }
      if (osc) SendOsc(osc, *frame);
      ++published;
    }
    if (osc) lo_address_free(osc);
  }

  void SendOsc(lo_address osc, const StreamFrameData& frame) {
    const std::vector<OscMessage> messages = StreamOscMessages(frame);
    size_t i = 0;
    while (i < messages.size()) {
      lo_bundle bundle = lo_bundle_new(LO_TT_IMMEDIATE);
      size_t bytes = 16;  // "#bundle\0" + time tag
      // Every bundle starts with the frame message, so a receiver knows which frame set a
      // split bundle's markers belong to.
      if (i > 0) {
        lo_message head = ToLo(messages[0]);
        bytes += 4 + lo_message_length(head, messages[0].address.c_str());
        lo_bundle_add_message(bundle, messages[0].address.c_str(), head);
      }
      do {
        lo_message m = ToLo(messages[i]);
        bytes += 4 + lo_message_length(m, messages[i].address.c_str());
        lo_bundle_add_message(bundle, messages[i].address.c_str(), m);
        ++i;
      } while (i < messages.size() && bytes < kOscBundleBytes);
      if (lo_send_bundle(osc, bundle) < 0) {
        ++osc_errors;
        if (std::optional<uint64_t> n = osc_log.Admit("osc", MonotonicNs()))
          spdlog::warn("stream: osc {}: {} ({} failed sends)", options.osc_target,
                       lo_address_errstr(osc), *n);
      }
      lo_bundle_free_recursive(bundle);
    }
  }
};

Result<std::unique_ptr<LiveStream>> LiveStream::Start(const LiveStreamOptions& options) {
  if (std::string e = options.Validate(); !e.empty())
    return Status::InvalidArgument("stream: " + e);
  auto impl = std::make_unique<Impl>(options);
  std::promise<Status> started;
  std::future<Status> result = started.get_future();
  impl->thread =
      std::thread([p = impl.get(), s = std::move(started)]() mutable { p->Run(std::move(s)); });
  Status s = result.get();
  if (!s.ok()) {
    impl->running = false;
    impl->thread.join();
    return s;
  }
  return std::unique_ptr<LiveStream>(new LiveStream(std::move(impl)));
}

LiveStream::LiveStream(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LiveStream::~LiveStream() { Close(); }

LiveStreamStats LiveStream::Close() {
  if (impl_->thread.joinable()) {
    impl_->running = false;
    impl_->thread.join();
    impl_->queue.Close();
  }
  return stats();
}

nlohmann::json ToJson(const LiveStreamStats& s) {
  return {{"endpoints", s.endpoints}, {"subscribers", s.subscribers},
          {"published", s.published}, {"dropped", s.dropped},
          {"refused", s.refused},     {"osc_send_errors", s.osc_send_errors}};
}

StreamFrameData StreamFrameOf(const AssembledSet& set, const TrackedSet& tracked) {
  StreamFrameData f;
  f.frame = set.frame_set.sequence;
  f.time_s = set.frame_set.time_s;
  for (const CameraObservations& c : set.frame_set.cameras) {
    if (c.timestamp_ns != 0 && (f.exposure_ns == 0 || c.timestamp_ns < f.exposure_ns))
      f.exposure_ns = c.timestamp_ns;
  }
  f.cameras = static_cast<int>(set.frame_set.cameras.size());
  f.cameras_missing = static_cast<int>(set.missing.size());
  f.tracked = tracked;
  return f;
}

void LiveStream::Publish(StreamFrameData frame) {
  // Stamped when the tracker hands it over: a subscriber's latency counts the queue too.
  frame.sent_unix_ns = WallNs();
  frame.sent_monotonic_ns = MonotonicNs();
  impl_->queue.Push(std::move(frame));
}

LiveStreamStats LiveStream::stats() const {
  LiveStreamStats s;
  s.published = impl_->published;
  s.dropped = impl_->queue.drops();
  s.subscribers = impl_->subscribers;
  s.refused = impl_->refused;
  s.osc_send_errors = impl_->osc_errors;
  s.endpoints = endpoints();
  return s;
}

std::vector<std::string> LiveStream::endpoints() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->endpoints;
}

}  // namespace ocelli
