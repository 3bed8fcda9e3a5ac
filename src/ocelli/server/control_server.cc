#include "ocelli/server/control_server.h"

#include <sys/random.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "ocelli/util/time.h"

namespace ocelli {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace fs = std::filesystem;
using tcp = asio::ip::tcp;
using nlohmann::json;

namespace {

std::string RandomToken() {
  unsigned char bytes[16];
  size_t got = 0;
  while (got < sizeof bytes) {
    const ssize_t n = getrandom(bytes + got, sizeof bytes - got, 0);
    if (n > 0) got += static_cast<size_t>(n);
  }
  std::string hex;
  char buf[3];
  for (unsigned char b : bytes) {
    std::snprintf(buf, sizeof buf, "%02x", b);
    hex += buf;
  }
  return hex;
}

// Constant-time comparison: the token is a secret.
bool SameSecret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

int HttpCode(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return 200;
    case StatusCode::kInvalidArgument:
      return 400;
    case StatusCode::kNotFound:
      return 404;
    case StatusCode::kUnavailable:
      return 409;
    case StatusCode::kDegenerate:
      return 422;
    default:
      return 500;
  }
}

std::string MimeType(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  static const std::map<std::string, std::string> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".ico", "image/x-icon"},
      {".woff2", "font/woff2"},
      {".map", "application/json"},
      {".txt", "text/plain; charset=utf-8"},
  };
  auto it = kTypes.find(ext);
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decoding; false on a broken escape.
bool UrlDecode(std::string_view in, std::string* out) {
  out->clear();
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '%') {
      if (i + 2 >= in.size()) return false;
      const int hi = HexValue(in[i + 1]), lo = HexValue(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      out->push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (in[i] == '+') {
      out->push_back(' ');
    } else {
      out->push_back(in[i]);
    }
  }
  return true;
}

struct Target {
  std::string path;
  std::map<std::string, std::string> query;
};

bool ParseTarget(std::string_view target, Target* t) {
  const size_t q = target.find('?');
  if (!UrlDecode(target.substr(0, q), &t->path)) return false;
  if (q == std::string_view::npos) return true;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    std::string_view pair = rest.substr(0, amp);
    const size_t eq = pair.find('=');
    std::string key, value;
    if (!UrlDecode(pair.substr(0, eq), &key)) return false;
    if (eq != std::string_view::npos && !UrlDecode(pair.substr(eq + 1), &value)) return false;
    if (!key.empty()) t->query[key] = value;
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return true;
}

std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const std::string part = path.substr(start, slash - start);
    if (!part.empty()) parts.push_back(part);
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return parts;
}

bool ParseId(const std::string& s, int64_t* id) {
  if (s.empty() || s.size() > 18) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  *id = std::stoll(s);
  return true;
}

}  // namespace

std::string ControlServerOptions::Validate() const {
  if (port < 0 || port > 65535) return "port must be 0..65535";
  if (!(max_rate_hz > 0) || max_rate_hz > 1000) return "max_rate_hz must be in (0, 1000]";
  if (client_queue < 1) return "client_queue must be at least 1";
  if (max_body_bytes < 1024) return "max_body_bytes must be at least 1024";
  if (idle_timeout_s < 1) return "idle_timeout_s must be at least 1";
  boost::system::error_code ec;
  asio::ip::make_address(bind_address, ec);
  if (ec) return "bind address '" + bind_address + "' is not an IP address";
  if (!web_root.empty() && !fs::exists(fs::path(web_root) / "index.html"))
    return "web root " + web_root + " has no index.html (build the page: make build)";
  return "";
}

json ToJson(const ControlServerStats& s) {
  return {{"clients", s.clients},
          {"frames_published", s.frames_published},
          {"frames_fanned_out", s.frames_fanned_out},
          {"frames_sent", s.frames_sent},
          {"frames_dropped", s.frames_dropped},
          {"messages_dropped", s.messages_dropped},
          {"requests", s.requests},
          {"unauthorized", s.unauthorized},
          {"bad_requests", s.bad_requests}};
}

std::string LiveFrameJson(const LiveFrame& f) {
  json markers = json::array();
  for (const LiveMarker& m : f.markers) {
    markers.push_back({{"id", m.id},
                       {"p", {m.x_mm, m.y_mm, m.z_mm}},
                       {"n_cameras", m.n_cameras},
                       {"residual_px", m.residual_px},
                       {"predicted", m.predicted}});
  }
  json j = {{"type", "frame"},          {"sequence", f.sequence},
            {"time_s", f.time_s},       {"out_wall_ns", f.out_wall_ns},
            {"sent_wall_ns", WallNs()}, {"markers", std::move(markers)}};
  return j.dump();
}

class WsSession;

struct ControlServer::Impl {
  ControlServerOptions options;
  std::shared_ptr<ControlBackend> backend;
  asio::io_context ioc{1};
  std::optional<tcp::acceptor> acceptor;
  std::thread thread;
  bool loopback = true;
  int port = 0;
  std::string token;
  std::string web_root;  // canonical

  // Publish -> I/O thread. A mutex rather than std::atomic<std::shared_ptr>: libstdc++
  // 12 implements that with a lock bit inside the control block's pointer, and TSan
  // reported each publish as a race with the I/O thread's load; frames come at most a
  // few hundred times a second, so a plain lock costs nothing and every checker sees it.
  class LatestFrame {
   public:
    std::shared_ptr<const LiveFrame> load() const {
      std::lock_guard<std::mutex> lock(mutex_);
      return frame_;
    }
    void store(std::shared_ptr<const LiveFrame> frame) {
      std::lock_guard<std::mutex> lock(mutex_);
      frame_.swap(frame);  // the old frame is freed after the lock is released
    }

   private:
    mutable std::mutex mutex_;
    std::shared_ptr<const LiveFrame> frame_;
  } latest;
  std::atomic<bool> wake_pending{false};
  int64_t fanned_sequence = -2;  // I/O thread

  // I/O thread only.
  std::set<std::shared_ptr<WsSession>> clients;

  std::atomic<uint64_t> frames_published{0}, frames_fanned_out{0}, frames_sent{0},
      frames_dropped{0}, messages_dropped{0}, requests{0}, unauthorized{0}, bad_requests{0};
  std::atomic<int> client_count{0};

  void Accept();
  void FanOut();
  bool Authorized(const http::request<http::string_body>& req, const Target& t,
                  bool* by_query) const;
  ControlServerStats Stats() const;
};

// One WebSocket client of /api/live. All its state lives on the I/O thread.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, ControlServer::Impl& server)
      : ws_(std::move(socket)), timer_(ws_.get_executor()), server_(server) {
    period_ns_ = static_cast<int64_t>(1e9 / server_.options.max_rate_hz);
  }

  void Run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(64 * 1024);
    ws_.async_accept(req, beast::bind_front_handler(&WsSession::OnAccept, shared_from_this()));
  }

  // A new frame (already serialised): it replaces one not yet sent.
  void OfferFrame(std::shared_ptr<const std::string> frame) {
    if (pending_frame_) server_.frames_dropped++;
    pending_frame_ = std::move(frame);
    MaybeSend();
  }

  void OfferMessage(std::shared_ptr<const std::string> message) {
    if (queue_.size() >= server_.options.client_queue) {
      queue_.pop_front();
      server_.messages_dropped++;
    }
    queue_.push_back(std::move(message));
    MaybeSend();
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    timer_.cancel();
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) return;
    server_.clients.insert(shared_from_this());
    server_.client_count = static_cast<int>(server_.clients.size());
    json hello = {{"type", "hello"},
                  {"max_rate_hz", server_.options.max_rate_hz},
                  {"server_wall_ns", WallNs()}};
    OfferMessage(std::make_shared<const std::string>(hello.dump()));
    // The newest frame right away, so a page shows the markers without waiting.
    if (std::shared_ptr<const LiveFrame> f = server_.latest.load())
      OfferFrame(std::make_shared<const std::string>(LiveFrameJson(*f)));
    DoRead();
  }

  void DoRead() {
    ws_.async_read(read_buffer_, beast::bind_front_handler(&WsSession::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, size_t) {
    if (ec) return Drop();
    const std::string text = beast::buffers_to_string(read_buffer_.data());
    read_buffer_.consume(read_buffer_.size());
    const json m = json::parse(text, nullptr, false);
    json reply;
    if (m.is_discarded() || !m.is_object() || !m.contains("type") || !m["type"].is_string()) {
      reply = {{"type", "error"}, {"error", "expected a JSON object with a string 'type'"}};
    } else if (m["type"] == "subscribe") {
      // The browser's own rate (its display), never above the server's cap.
      const json& r = m.contains("max_rate_hz") ? m["max_rate_hz"] : json();
      if (!r.is_number() || !(r.get<double>() > 0)) {
        reply = {{"type", "error"}, {"error", "subscribe: max_rate_hz must be a positive number"}};
      } else {
        const double hz = std::min(r.get<double>(), server_.options.max_rate_hz);
        period_ns_ = static_cast<int64_t>(1e9 / hz);
        // Acknowledged mode: at most kAckWindow frames the client has not yet handled,
        // so a browser busy drawing gets the newest frame when it is ready, not a
        // backlog of old ones queued in its socket.
        ack_mode_ = m.contains("ack") && m["ack"].is_boolean() && m["ack"].get<bool>();
        unacked_ = 0;
        reply = {{"type", "subscribed"}, {"max_rate_hz", hz}, {"ack", ack_mode_}};
      }
    } else if (m["type"] == "ack") {
      if (unacked_ > 0) --unacked_;
      MaybeSend();
      return DoRead();
    } else if (m["type"] == "ping") {
      reply = {{"type", "pong"}, {"server_wall_ns", WallNs()}};
      if (m.contains("t")) reply["t"] = m["t"];
    } else {
      reply = {{"type", "error"}, {"error", "unknown message type (subscribe, ack, ping)"}};
    }
    OfferMessage(std::make_shared<const std::string>(reply.dump()));
    DoRead();
  }

  void MaybeSend() {
    if (writing_ || closed_) return;
    std::shared_ptr<const std::string> next;
    bool is_frame = false;
    if (!queue_.empty()) {
      next = std::move(queue_.front());
      queue_.pop_front();
    } else if (pending_frame_) {
      if (ack_mode_ && unacked_ >= kAckWindow) return;  // the ack calls MaybeSend
      const int64_t now = SteadyNs();
      if (now < next_frame_ns_) {
        if (!timer_armed_) {
          timer_armed_ = true;
          timer_.expires_after(std::chrono::nanoseconds(next_frame_ns_ - now));
          timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
            self->timer_armed_ = false;
            if (!ec) self->MaybeSend();
          });
        }
        return;
      }
      // An eighth of slack: frames that arrive at the requested rate with some jitter
      // pass at once instead of waiting for the timer.
      next_frame_ns_ = now + period_ns_ - period_ns_ / 8;
      next = std::move(pending_frame_);
      pending_frame_.reset();
      is_frame = true;
      if (ack_mode_) ++unacked_;
    } else {
      return;
    }
    writing_ = true;
    ws_.text(true);
    ws_.async_write(asio::buffer(*next),
                    [self = shared_from_this(), next, is_frame](beast::error_code ec, size_t) {
                      self->writing_ = false;
                      if (ec) return self->Drop();
                      if (is_frame) self->server_.frames_sent++;
                      self->MaybeSend();
                    });
  }

  void Drop() {
    Close();
    server_.clients.erase(shared_from_this());
    server_.client_count = static_cast<int>(server_.clients.size());
  }

  static int64_t SteadyNs() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer read_buffer_;
  asio::steady_timer timer_;
  ControlServer::Impl& server_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  std::shared_ptr<const std::string> pending_frame_;
  bool writing_ = false;
  bool timer_armed_ = false;
  bool closed_ = false;
  bool ack_mode_ = false;
  int unacked_ = 0;
  static constexpr int kAckWindow = 2;
  int64_t period_ns_ = 0;
  int64_t next_frame_ns_ = 0;
};

// One HTTP connection (keep-alive): reads requests, answers them one at a time, and
// hands the socket to a WsSession on an upgrade to /api/live.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, ControlServer::Impl& server)
      : stream_(std::move(socket)), server_(server) {}

  void Run() { DoRead(); }

 private:
  void DoRead() {
    parser_.emplace();
    parser_->body_limit(server_.options.max_body_bytes);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(server_.options.idle_timeout_s));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&HttpSession::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, size_t) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == asio::error::connection_reset || ec == asio::error::eof) {
      return Close();
    }
    if (ec) {
      // Malformed HTTP: say what, then close (the stream cannot be trusted further).
      server_.bad_requests++;
      const bool too_big = ec == http::error::body_limit || ec == http::error::header_limit;
      close_after_write_ = true;
      req_ = {};
      return SendJson(too_big ? 413 : 400, {{"error", "malformed request: " + ec.message()}});
    }
    req_ = parser_->release();
    server_.requests++;
    set_cookie_.clear();
    Target target;
    if (!ParseTarget(std::string_view(req_.target().data(), req_.target().size()), &target)) {
      server_.bad_requests++;
      return SendJson(400, {{"error", "malformed URL (bad percent-escape)"}});
    }
    bool by_query = false;
    if (!server_.Authorized(req_, target, &by_query)) {
      server_.unauthorized++;
      return SendJson(401, {{"error",
                             "this server is bound to a non-loopback address: every request "
                             "needs the token printed at start-up (Authorization: Bearer TOKEN "
                             "or ?token=TOKEN)"}});
    }
    // A page opened with ?token= loads its scripts and images without it: a cookie
    // (this path only, not readable by scripts) carries the token for those.
    if (by_query)
      set_cookie_ = "ocelli_token=" + server_.token + "; Path=/; HttpOnly; SameSite=Strict";
    if (websocket::is_upgrade(req_)) {
      if (target.path != "/api/live")
        return SendJson(404, {{"error", "WebSocket only at /api/live"}});
      stream_.expires_never();
      std::make_shared<WsSession>(stream_.release_socket(), server_)->Run(std::move(req_));
      return;
    }
    try {
      Route(target);
    } catch (const json::exception& e) {
      server_.bad_requests++;
      SendJson(400, {{"error", std::string("bad JSON value: ") + e.what()}});
    } catch (const std::exception& e) {
      SendJson(500, {{"error", std::string("internal error: ") + e.what()}});
    }
  }

  // The request body as a JSON object ({} when empty); nullopt after answering 400.
  std::optional<json> BodyObject() {
    if (req_.body().empty()) return json::object();
    json j = json::parse(req_.body(), nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      server_.bad_requests++;
      SendJson(400, {{"error", "the body must be a JSON object"}});
      return std::nullopt;
    }
    return j;
  }

  void Reply(const Result<json>& r) {
    if (r.ok()) return SendJson(200, *r);
    if (r.status().code() == StatusCode::kInvalidArgument) server_.bad_requests++;
    SendJson(HttpCode(r.status().code()), {{"error", r.status().message()}});
  }

  void Route(const Target& t) {
    ControlBackend& b = *server_.backend;
    const http::verb verb = req_.method();
    const bool get = verb == http::verb::get || verb == http::verb::head;
    const bool post = verb == http::verb::post || verb == http::verb::put;
    const std::vector<std::string> p = SplitPath(t.path);
    auto method_not_allowed = [&](const char* allowed) {
      SendJson(405, {{"error", std::string("method not allowed here; use ") + allowed}});
    };
    if (p.empty() || p[0] != "api") return ServeStatic(t.path);
    if (p.size() == 1) return SendJson(404, {{"error", "no such endpoint (docs/api.md)"}});
    const std::string& what = p[1];
    if (what == "status" && p.size() == 2) {
      if (!get) return method_not_allowed("GET");
      json j = b.StatusJson();
      j["server"] = ToJson(server_.Stats());
      return SendJson(200, j);
    }
    if (what == "server" && p.size() == 2) {
      if (!get) return method_not_allowed("GET");
      return SendJson(200, ToJson(server_.Stats()));
    }
    if (what == "rig" && p.size() == 2) {
      if (!get) return method_not_allowed("GET");
      return SendJson(200, b.RigJson());
    }
    if (what == "parameters" && p.size() == 2) {
      if (get) return SendJson(200, b.ParametersJson());
      if (!post) return method_not_allowed("GET, PUT or POST");
      std::optional<json> body = BodyObject();
      if (!body) return;
      if (!body->contains("values") || !(*body)["values"].is_object()) {
        server_.bad_requests++;
        return SendJson(400, {{"error", "expected {\"values\": {\"name\": value, ...}}"}});
      }
      return Reply(b.SetParameters((*body)["values"]));
    }
    if (what == "run" && p.size() == 2) {
      if (!post) return method_not_allowed("POST");
      std::optional<json> body = BodyObject();
      if (!body) return;
      if (!body->contains("action") || !(*body)["action"].is_string()) {
        server_.bad_requests++;
        return SendJson(400, {{"error", "expected {\"action\": \"stop\"}"}});
      }
      return Reply(b.RunAction((*body)["action"].get<std::string>()));
    }
    if (what == "recordings") {
      if (p.size() == 2) {
        if (!get) return method_not_allowed("GET");
        return SendJson(200, b.RecordingsJson());
      }
      if (p.size() == 3 && p[2] == "start") {
        if (!post) return method_not_allowed("POST");
        std::optional<json> body = BodyObject();
        if (!body) return;
        std::string name;
        if (body->contains("name")) {
          if (!(*body)["name"].is_string()) {
            server_.bad_requests++;
            return SendJson(400, {{"error", "name must be a string"}});
          }
          name = (*body)["name"].get<std::string>();
        }
        return Reply(b.StartRecording(name));
      }
      if (p.size() == 3 && p[2] == "stop") {
        if (!post) return method_not_allowed("POST");
        return Reply(b.StopRecording());
      }
      if (p.size() == 3) {
        if (!get) return method_not_allowed("GET");
        const size_t dot = p[2].rfind('.');
        if (dot == std::string::npos) {
          return SendJson(404, {{"error", "download as /api/recordings/NAME.csv|trc|c3d"}});
        }
        Result<DownloadFile> f = b.RecordingFile(p[2].substr(0, dot), p[2].substr(dot + 1));
        if (!f.ok()) return Reply(f.status());
        return SendFile(f->path, f->content_type, f->filename);
      }
    }
    if (what == "cameras" && p.size() == 4) {
      int64_t id = 0;
      if (!ParseId(p[2], &id)) {
        server_.bad_requests++;
        return SendJson(400, {{"error", "camera id must be a non-negative integer"}});
      }
      if (p[3] == "thumbnail") {
        if (!get) return method_not_allowed("GET");
        Result<ImageBytes> img = b.Thumbnail(id);
        if (!img.ok()) return Reply(img.status());
        http::response<http::string_body> res{http::status::ok, req_.version()};
        res.set(http::field::content_type, img->content_type);
        res.set(http::field::cache_control, "no-store");
        res.set("X-Ocelli-Sequence", std::to_string(img->sequence));
        res.body() = std::move(img->data);
        return Send(std::move(res));
      }
      if (p[3] == "view") {
        if (!get) return method_not_allowed("GET");
        return Reply(b.CameraView(id));
      }
      if (p[3] == "settings") {
        if (!post) return method_not_allowed("POST or PUT");
        std::optional<json> body = BodyObject();
        if (!body) return;
        return Reply(b.SetCameraSettings(id, *body));
      }
    }
    if (what == "calibration") {
      if (p.size() == 2) {
        if (!get) return method_not_allowed("GET");
        return SendJson(200, b.CalibrationJson());
      }
      if (p.size() == 3) {
        if (!post) return method_not_allowed("POST");
        std::optional<json> body = BodyObject();
        if (!body) return;
        return Reply(b.CalibrationAction(p[2], *body));
      }
    }
    SendJson(404, {{"error", "no such endpoint: " + t.path + " (docs/api.md)"}});
  }

  void ServeStatic(const std::string& path) {
    if (req_.method() != http::verb::get && req_.method() != http::verb::head) {
      return SendJson(405, {{"error", "static files are GET only"}});
    }
    if (server_.web_root.empty()) {
      return SendJson(404, {{"error", "this server has no web root (the page was not built)"}});
    }
    std::string rel = path == "/" || path.empty() ? "index.html" : path.substr(1);
    if (rel.find('\0') != std::string::npos) return SendJson(400, {{"error", "bad path"}});
    std::error_code ec;
    const fs::path full = fs::weakly_canonical(fs::path(server_.web_root) / rel, ec);
    // No escape from the web root (.., symlinks out).
    const std::string s = full.string();
    if (ec || s.compare(0, server_.web_root.size(), server_.web_root) != 0 ||
        (s.size() > server_.web_root.size() && s[server_.web_root.size()] != '/')) {
      return SendJson(404, {{"error", "not found: " + path}});
    }
    if (!fs::is_regular_file(full, ec)) return SendJson(404, {{"error", "not found: " + path}});
    SendFile(s, MimeType(s), "");
  }

  void SendFile(const std::string& path, const std::string& type, const std::string& filename) {
    beast::error_code ec;
    http::file_body::value_type body;
    body.open(path.c_str(), beast::file_mode::scan, ec);
    if (ec) return SendJson(404, {{"error", "cannot open " + fs::path(path).filename().string()}});
    const uint64_t size = body.size();
    http::response<http::file_body> res{std::piecewise_construct, std::make_tuple(std::move(body)),
                                        std::make_tuple(http::status::ok, req_.version())};
    res.set(http::field::content_type, type);
    if (!filename.empty()) {
      res.set(http::field::content_disposition, "attachment; filename=\"" + filename + "\"");
      res.set(http::field::cache_control, "no-store");
    } else if (path.find("/assets/") != std::string::npos) {
      res.set(http::field::cache_control, "max-age=31536000, immutable");  // hashed names
    } else {
      res.set(http::field::cache_control, "no-cache");
    }
    res.content_length(size);
    res.keep_alive(req_.keep_alive());
    if (req_.method() == http::verb::head) {
      http::response<http::empty_body> head{http::status::ok, req_.version()};
      head.set(http::field::content_type, type);
      head.content_length(size);
      return Send(std::move(head));
    }
    Send(std::move(res));
  }

  void SendJson(int code, const json& j) {
    http::response<http::string_body> res{static_cast<http::status>(code), req_.version()};
    res.set(http::field::content_type, "application/json");
    res.set(http::field::cache_control, "no-store");
    res.body() = j.dump();
    Send(std::move(res));
  }

  template <class Body>
  void Send(http::response<Body>&& res) {
    res.set(http::field::server, "ocelli");
    if (!set_cookie_.empty()) res.set(http::field::set_cookie, set_cookie_);
    res.keep_alive(!close_after_write_ && req_.keep_alive());
    res.prepare_payload();
    auto sp = std::make_shared<http::response<Body>>(std::move(res));
    http::async_write(stream_, *sp, [self = shared_from_this(), sp](beast::error_code ec, size_t) {
      if (ec || sp->need_eof()) return self->Close();
      self->DoRead();
    });
  }

  void Close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  ControlServer::Impl& server_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::request<http::string_body> req_;
  std::string set_cookie_;
  bool close_after_write_ = false;
};

bool ControlServer::Impl::Authorized(const http::request<http::string_body>& req, const Target& t,
                                     bool* by_query) const {
  if (loopback) return true;
  auto auth = req.find(http::field::authorization);
  if (auth != req.end()) {
    const std::string_view v(auth->value().data(), auth->value().size());
    if (v.substr(0, 7) == "Bearer " && SameSecret(v.substr(7), token)) return true;
  }
  auto q = t.query.find("token");
  if (q != t.query.end() && SameSecret(q->second, token)) {
    *by_query = true;
    return true;
  }
  auto cookie = req.find(http::field::cookie);
  if (cookie != req.end()) {
    const std::string c(cookie->value().data(), cookie->value().size());
    const std::string key = "ocelli_token=";
    size_t at = c.find(key);
    while (at != std::string::npos) {
      if (at == 0 || c[at - 1] == ' ' || c[at - 1] == ';') {
        const size_t end = c.find(';', at);
        const std::string v = c.substr(
            at + key.size(), end == std::string::npos ? std::string::npos : end - at - key.size());
        if (SameSecret(v, token)) return true;
      }
      at = c.find(key, at + 1);
    }
  }
  return false;
}

void ControlServer::Impl::Accept() {
  acceptor->async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) {
      socket.set_option(tcp::no_delay(true), ec);
      std::make_shared<HttpSession>(std::move(socket), *this)->Run();
    }
    Accept();
  });
}

void ControlServer::Impl::FanOut() {
  wake_pending = false;
  std::shared_ptr<const LiveFrame> f = latest.load();
  if (!f || f->sequence == fanned_sequence) return;
  fanned_sequence = f->sequence;
  frames_fanned_out++;
  if (clients.empty()) return;
  // Serialised once, shared by every client.
  auto text = std::make_shared<const std::string>(LiveFrameJson(*f));
  for (const std::shared_ptr<WsSession>& c : std::vector(clients.begin(), clients.end()))
    c->OfferFrame(text);
}

ControlServer::ControlServer(const ControlServerOptions& options,
                             std::shared_ptr<ControlBackend> backend)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->backend = std::move(backend);
}

ControlServer::~ControlServer() { Stop(); }

Status ControlServer::Start() {
  Impl& s = *impl_;
  if (std::string e = s.options.Validate(); !e.empty()) return Status::InvalidArgument(e);
  if (!s.backend) return Status::InvalidArgument("control server: no backend");
  if (!s.options.web_root.empty()) s.web_root = fs::canonical(s.options.web_root).string();
  const asio::ip::address address = asio::ip::make_address(s.options.bind_address);
  s.loopback = address.is_loopback();
  s.token = s.options.token.empty() ? RandomToken() : s.options.token;
  beast::error_code ec;
  s.acceptor.emplace(s.ioc);
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(s.options.port));
  s.acceptor->open(endpoint.protocol(), ec);
  if (!ec) s.acceptor->set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor->bind(endpoint, ec);
  if (!ec) s.acceptor->listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    s.acceptor.reset();
    return Status::IoError("control server: cannot listen on " + s.options.bind_address + ":" +
                           std::to_string(s.options.port) + ": " + ec.message());
  }
  s.port = s.acceptor->local_endpoint().port();
  s.Accept();
  s.thread = std::thread([&s] { s.ioc.run(); });
  return Status::Ok();
}

void ControlServer::Stop() {
  Impl& s = *impl_;
  if (!s.thread.joinable()) return;
  asio::post(s.ioc, [&s] {
    beast::error_code ec;
    if (s.acceptor) s.acceptor->close(ec);
    for (const std::shared_ptr<WsSession>& c : s.clients) c->Close();
    s.clients.clear();
    s.client_count = 0;
    // Open HTTP connections are cut: their handlers are destroyed with the context.
    s.ioc.stop();
  });
  s.thread.join();
}

int ControlServer::port() const { return impl_->port; }
const std::string& ControlServer::web_root() const { return impl_->options.web_root; }
bool ControlServer::token_required() const { return !impl_->loopback; }
const std::string& ControlServer::token() const { return impl_->token; }

std::string ControlServer::url() const {
  std::string host = impl_->options.bind_address;
  if (host == "0.0.0.0" || host == "::") host = "127.0.0.1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  std::string u = "http://" + host + ":" + std::to_string(impl_->port) + "/";
  if (token_required()) u += "?token=" + impl_->token;
  return u;
}

void ControlServer::Publish(std::shared_ptr<const LiveFrame> frame) {
  Impl& s = *impl_;
  s.frames_published.fetch_add(1, std::memory_order_relaxed);
  s.latest.store(std::move(frame));
  if (!s.wake_pending.exchange(true)) asio::post(s.ioc, [&s] { s.FanOut(); });
}

ControlServerStats ControlServer::stats() const { return impl_->Stats(); }

ControlServerStats ControlServer::Impl::Stats() const {
  const Impl& s = *this;
  ControlServerStats st;
  st.clients = s.client_count.load();
  st.frames_published = s.frames_published.load();
  st.frames_fanned_out = s.frames_fanned_out.load();
  st.frames_sent = s.frames_sent.load();
  st.frames_dropped = s.frames_dropped.load();
  st.messages_dropped = s.messages_dropped.load();
  st.requests = s.requests.load();
  st.unauthorized = s.unauthorized.load();
  st.bad_requests = s.bad_requests.load();
  return st;
}

}  // namespace ocelli
