// The control server against a fake backend, through Beast's own HTTP and WebSocket
// clients on loopback: API round trips, the token rule, bad input, static files, and the
// real-time promises (a stalled browser does not hold up the publisher or the others;
// a client gets no more frames than it asked for).
#include "ocelli/server/control_server.h"

#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace ocelli {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using nlohmann::json;

class FakeBackend : public ControlBackend {
 public:
  json StatusJson() override { return {{"run", {{"state", "running"}}}}; }
  json RigJson() override { return {{"cameras", json::array({{{"id", 3}}})}}; }
  json ParametersJson() override {
    std::lock_guard<std::mutex> lock(mutex_);
    return {{"values", values_}};
  }
  Result<json> SetParameters(const json& values) override {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = values.begin(); it != values.end(); ++it) {
      if (it.key() != "threshold" || !it.value().is_number())
        return Status::InvalidArgument("bad parameter " + it.key());
      values_[it.key()] = it.value();
    }
    return json{{"sent", values}};
  }
  Result<json> SetCameraSettings(int64_t camera, const json& s) override {
    if (camera != 3) return Status::NotFound("no camera " + std::to_string(camera));
    return json{{"camera", camera}, {"sent", s}};
  }
  Result<json> RunAction(const std::string& a) override {
    if (a != "stop") return Status::InvalidArgument("no action " + a);
    return json{{"state", "stopping"}};
  }
  Result<json> StartRecording(const std::string& name) override { return json{{"name", name}}; }
  Result<json> StopRecording() override { return Status::Unavailable("none active"); }
  json RecordingsJson() override { return {{"recordings", json::array()}}; }
  Result<DownloadFile> RecordingFile(const std::string& name, const std::string& f) override {
    if (name == "take1" && f == "csv") return DownloadFile{download_path, "text/csv", "take1.csv"};
    return Status::NotFound("no " + name + "." + f);
  }
  Result<ImageBytes> Thumbnail(int64_t) override { return ImageBytes{"image/png", "PNGDATA", 7}; }
  Result<json> CameraView(int64_t camera) override { return json{{"camera", camera}}; }
  json CalibrationJson() override { return {{"job", nullptr}}; }
  Result<json> CalibrationAction(const std::string& a, const json&) override {
    return Status::NotFound("no action " + a);
  }

  std::string download_path;

 private:
  std::mutex mutex_;
  json values_ = {{"threshold", 40}};
};

struct Reply {
  int status = 0;
  json body;
  std::string raw;
  std::string content_type;
};

Reply Request(int port, http::verb verb, const std::string& target, const std::string& body = "",
              const std::string& bearer = "") {
  asio::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, "127.0.0.1");
  if (!bearer.empty()) req.set(http::field::authorization, "Bearer " + bearer);
  if (!body.empty()) {
    req.body() = body;
    req.set(http::field::content_type, "application/json");
  }
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  Reply r;
  r.status = res.result_int();
  r.raw = res.body();
  r.content_type = std::string(res[http::field::content_type]);
  r.body = json::parse(res.body(), nullptr, false);
  return r;
}

// Raw bytes in, whatever comes back (until the server closes).
std::string RawExchange(int port, const std::string& bytes) {
  asio::io_context ioc;
  tcp::socket s(ioc);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  asio::write(s, asio::buffer(bytes));
  std::string out;
  beast::error_code ec;
  char buf[4096];
  while (true) {
    const size_t n = s.read_some(asio::buffer(buf), ec);
    if (ec) break;
    out.append(buf, n);
  }
  return out;
}

std::unique_ptr<ControlServer> StartServer(std::shared_ptr<ControlBackend> b,
                                           ControlServerOptions o = {}) {
  o.port = 0;
  auto s = std::make_unique<ControlServer>(o, std::move(b));
  Status st = s->Start();
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

TEST(ControlServer, ApiRoundTrips) {
  auto backend = std::make_shared<FakeBackend>();
  auto server = StartServer(backend);
  EXPECT_FALSE(server->token_required());
  Reply r = Request(server->port(), http::verb::get, "/api/parameters");
  ASSERT_EQ(r.status, 200) << r.raw;
  EXPECT_EQ(r.body["values"]["threshold"], 40);
  r = Request(server->port(), http::verb::put, "/api/parameters",
              R"({"values": {"threshold": 55}})");
  ASSERT_EQ(r.status, 200) << r.raw;
  r = Request(server->port(), http::verb::get, "/api/parameters");
  EXPECT_EQ(r.body["values"]["threshold"], 55);  // read back what was written
  r = Request(server->port(), http::verb::get, "/api/status");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body["run"]["state"], "running");
  EXPECT_TRUE(r.body["server"].contains("clients"));
  EXPECT_EQ(Request(server->port(), http::verb::get, "/api/rig").body["cameras"][0]["id"], 3);
  r = Request(server->port(), http::verb::post, "/api/cameras/3/settings", R"({"gain_db": 6})");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body["sent"]["gain_db"], 6);
  EXPECT_EQ(Request(server->port(), http::verb::post, "/api/cameras/9/settings", "{}").status, 404);
  r = Request(server->port(), http::verb::get, "/api/cameras/3/thumbnail");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.raw, "PNGDATA");
  EXPECT_EQ(r.content_type, "image/png");
  EXPECT_EQ(Request(server->port(), http::verb::post, "/api/run", R"({"action":"stop"})").status,
            200);
  EXPECT_EQ(Request(server->port(), http::verb::post, "/api/recordings/stop").status, 409);
  // A download is the file's bytes.
  const std::string dir = ::testing::TempDir() + "/control_server_dl";
  std::filesystem::create_directories(dir);
  backend->download_path = dir + "/take1.csv";
  std::ofstream(backend->download_path) << "frame,time_s\n1,0.5\n";
  r = Request(server->port(), http::verb::get, "/api/recordings/take1.csv");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.raw, "frame,time_s\n1,0.5\n");
  EXPECT_EQ(Request(server->port(), http::verb::get, "/api/recordings/take2.csv").status, 404);
}

TEST(ControlServer, BadInputGets400WithAMessageAndNeverStopsTheServer) {
  auto server = StartServer(std::make_shared<FakeBackend>());
  const int port = server->port();
  auto expect_error = [&](const Reply& r, int code) {
    EXPECT_EQ(r.status, code) << r.raw;
    ASSERT_TRUE(r.body.is_object()) << r.raw;
    EXPECT_FALSE(r.body.value("error", "").empty()) << r.raw;
  };
  expect_error(Request(port, http::verb::put, "/api/parameters", "{not json"), 400);
  expect_error(Request(port, http::verb::put, "/api/parameters", "[1, 2]"), 400);
  expect_error(Request(port, http::verb::put, "/api/parameters", R"({"values": 3})"), 400);
  expect_error(Request(port, http::verb::put, "/api/parameters", R"({"values": {"x": 1}})"), 400);
  expect_error(Request(port, http::verb::post, "/api/run", R"({"action": 7})"), 400);
  expect_error(Request(port, http::verb::post, "/api/recordings/start", R"({"name": []})"), 400);
  expect_error(Request(port, http::verb::get, "/api/cameras/x1/thumbnail"), 400);
  expect_error(Request(port, http::verb::get, "/api/cameras/99999999999999999999/view"), 400);
  expect_error(Request(port, http::verb::get, "/api/nothing"), 404);
  expect_error(Request(port, http::verb::get, "/api/status%zz"), 400);
  expect_error(Request(port, http::verb::delete_, "/api/status"), 405);
  // Not HTTP at all, and a body over the limit: an answer, then the connection closes.
  std::string raw = RawExchange(port, "\x16\x03\x01 garbage\r\n\r\n");
  EXPECT_NE(raw.find("400"), std::string::npos) << raw;
  EXPECT_NE(raw.find("malformed"), std::string::npos) << raw;
  raw = RawExchange(port,
                    "PUT /api/parameters HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999\r\n"
                    "\r\n{");
  EXPECT_NE(raw.find("413"), std::string::npos) << raw;
  // Still serving.
  EXPECT_EQ(Request(port, http::verb::get, "/api/status").status, 200);
  EXPECT_GE(server->stats().bad_requests, 10u);
}

TEST(ControlServer, NonLoopbackBindingRefusesRequestsWithoutTheToken) {
  // The rule is about the binding: bound to every interface, even a request from
  // 127.0.0.1 needs the token.
  ControlServerOptions o;
  o.bind_address = "0.0.0.0";
  auto server = StartServer(std::make_shared<FakeBackend>(), o);
  ASSERT_TRUE(server->token_required());
  const std::string token = server->token();
  ASSERT_EQ(token.size(), 32u);
  EXPECT_NE(server->url().find("?token=" + token), std::string::npos);
  const int port = server->port();
  for (const char* target : {"/api/status", "/api/parameters", "/", "/api/recordings/a.csv"}) {
    Reply r = Request(port, http::verb::get, target);
    EXPECT_EQ(r.status, 401) << target;
    EXPECT_NE(r.body.value("error", "").find("token"), std::string::npos);
  }
  EXPECT_EQ(Request(port, http::verb::get, "/api/status", "", "wrong" + token).status, 401);
  EXPECT_EQ(Request(port, http::verb::get, "/api/status?token=" + token.substr(1)).status, 401);
  EXPECT_EQ(Request(port, http::verb::get, "/api/status", "", token).status, 200);
  EXPECT_EQ(Request(port, http::verb::get, "/api/status?token=" + token).status, 200);
  EXPECT_EQ(server->stats().unauthorized, 6u);
  // A WebSocket without the token is refused too.
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  beast::error_code ec;
  ws.handshake("127.0.0.1", "/api/live", ec);
  EXPECT_TRUE(ec) << "handshake without the token succeeded";

  // Loopback binding: no token needed.
  auto local = StartServer(std::make_shared<FakeBackend>());
  EXPECT_EQ(Request(local->port(), http::verb::get, "/api/status").status, 200);
}

TEST(ControlServer, ServesTheBuiltPageAndNothingOutsideIt) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(::testing::TempDir()) / "control_server_web" / "dist";
  fs::create_directories(root / "assets");
  std::ofstream(root / "index.html") << "<html>ocelli</html>";
  std::ofstream(root / "assets" / "app.js") << "console.log(1)";
  std::ofstream(root.parent_path() / "secret.txt") << "secret";
  ControlServerOptions o;
  o.web_root = root.string();
  auto server = StartServer(std::make_shared<FakeBackend>(), o);
  Reply r = Request(server->port(), http::verb::get, "/");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.raw, "<html>ocelli</html>");
  EXPECT_NE(r.content_type.find("text/html"), std::string::npos);
  r = Request(server->port(), http::verb::get, "/assets/app.js");
  EXPECT_EQ(r.raw, "console.log(1)");
  EXPECT_NE(r.content_type.find("javascript"), std::string::npos);
  EXPECT_EQ(Request(server->port(), http::verb::get, "/../secret.txt").status, 404);
  EXPECT_EQ(Request(server->port(), http::verb::get, "/%2e%2e/secret.txt").status, 404);
  EXPECT_EQ(Request(server->port(), http::verb::get, "/missing.js").status, 404);
  // A web root without the page is refused at start.
  o.web_root = root.parent_path().string() + "/nothing";
  ControlServer bad(o, std::make_shared<FakeBackend>());
  EXPECT_EQ(bad.Start().code(), StatusCode::kInvalidArgument);
}

std::shared_ptr<const LiveFrame> MakeFrame(int64_t sequence, int markers) {
  auto f = std::make_shared<LiveFrame>();
  f->sequence = sequence;
  f->time_s = sequence / 30.0;
  for (int i = 0; i < markers; ++i) f->markers.push_back({i, 1.0 * i, 2.0, 3.0, 4, 0.1, false});
  return f;
}

struct WsClient {
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  explicit WsClient(int port, int receive_buffer = 0) {
    tcp::socket& s = beast::get_lowest_layer(ws).socket();
    s.open(tcp::v4());
    if (receive_buffer > 0) s.set_option(asio::socket_base::receive_buffer_size(receive_buffer));
    s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    ws.handshake("127.0.0.1", "/api/live");
  }
  json Read() {
    beast::flat_buffer b;
    ws.read(b);
    return json::parse(beast::buffers_to_string(b.data()));
  }
  // Reads until a frame with `sequence` arrives; returns the frames read.
  int ReadFramesUntil(int64_t sequence) {
    int frames = 0;
    while (true) {
      json m = Read();
      if (m["type"] != "frame") continue;
      ++frames;
      if (m["sequence"] == sequence) return frames;
    }
  }
};

TEST(ControlServer, StalledClientDoesNotBlockThePublisherOrOtherClients) {
  auto server = StartServer(std::make_shared<FakeBackend>());
  // A browser that never reads, with a tiny receive buffer: its socket fills at once.
  WsClient stalled(server->port(), 4096);
  WsClient good(server->port());
  EXPECT_EQ(good.Read()["type"], "hello");
  // Both registered before publishing (the server counts clients on its thread).
  for (int i = 0; i < 2000 && server->stats().clients < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(server->stats().clients, 2);
  std::thread reader([&] { good.ReadFramesUntil(3999); });
  // 4000 frames of 200 markers (~20 kB of JSON each, 80 MB in all: far more than the
  // stalled socket's buffers hold) as fast as the publisher can.
  const auto t0 = std::chrono::steady_clock::now();
  double worst_ms = 0;
  for (int k = 0; k < 4000; ++k) {
    auto f = MakeFrame(k, 200);
    const auto a = std::chrono::steady_clock::now();
    server->Publish(std::move(f));
    worst_ms = std::max(
        worst_ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    // The tracker's pace is bounded by its own work; a short pause between frames lets
    // the server thread run on 2 loaded cores.
    if (k % 100 == 99) std::this_thread::yield();
  }
  const double total_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  reader.join();  // the good client got the newest frame despite the stalled one
  std::printf("4000 publishes: %.3f s, worst %.3f ms\n", total_s, worst_ms);
  // A publish is a pointer swap and at most one post: if it waited for a client, the
  // stalled one would hold it for ever (the test would time out, not just run slow).
  EXPECT_LT(total_s, 2.0);
  const ControlServerStats st = server->stats();
  EXPECT_EQ(st.frames_published, 4000u);
  EXPECT_GT(st.frames_dropped, 0u);  // the stalled client's slot was overwritten
  EXPECT_EQ(st.clients, 2);
}

TEST(ControlServer, AClientGetsNoMoreFramesThanItAskedFor) {
  ControlServerOptions o;
  o.max_rate_hz = 60;
  auto server = StartServer(std::make_shared<FakeBackend>(), o);
  WsClient c(server->port());
  EXPECT_EQ(c.Read()["type"], "hello");
  c.ws.write(asio::buffer(std::string(R"({"type":"subscribe","max_rate_hz":10})")));
  json m = c.Read();
  ASSERT_EQ(m["type"], "subscribed") << m.dump();
  EXPECT_EQ(m["max_rate_hz"], 10);
  // Bad messages get an error back, and the connection lives on.
  c.ws.write(asio::buffer(std::string("nonsense")));
  EXPECT_EQ(c.Read()["type"], "error");
  c.ws.write(asio::buffer(std::string(R"({"type":"subscribe","max_rate_hz":-1})")));
  EXPECT_EQ(c.Read()["type"], "error");
  // Publish at ~1 kHz for 1 s, then a last frame.
  std::atomic<int> frames{0};
  std::thread reader([&] { frames = c.ReadFramesUntil(1000000); });
  const auto t0 = std::chrono::steady_clock::now();
  int k = 0;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(1)) {
    server->Publish(MakeFrame(k++, 3));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const double elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  server->Publish(MakeFrame(1000000, 3));
  reader.join();
  // 10 Hz with the server's 1/8 slack, plus the last frame and one in flight. A slow
  // machine only lowers the count; it can never raise it.
  const double bound = (elapsed_s + 0.2) * 10 * 8.0 / 7.0 + 2;
  std::printf("%d frames published, %d received in %.2f s (bound %.1f)\n", k, frames.load(),
              elapsed_s, bound);
  EXPECT_LE(frames.load(), bound);
  EXPECT_GE(frames.load(), 2);
}

TEST(ControlServer, AcknowledgedClientsGetTheNewestFrameWhenReady) {
  auto server = StartServer(std::make_shared<FakeBackend>());
  WsClient c(server->port());
  EXPECT_EQ(c.Read()["type"], "hello");
  c.ws.write(asio::buffer(std::string(R"({"type":"subscribe","max_rate_hz":1000,"ack":true})")));
  ASSERT_EQ(c.Read()["ack"], true);
  // Two frames go out unacknowledged (the window)...
  server->Publish(MakeFrame(0, 3));
  ASSERT_EQ(c.Read()["sequence"], 0);
  server->Publish(MakeFrame(1, 3));
  ASSERT_EQ(c.Read()["sequence"], 1);
  // ... the rest wait in the latest-wins slot.
  for (int k = 2; k < 200; ++k) server->Publish(MakeFrame(k, 3));
  // The window is full: the answer to a ping comes before any further frame.
  c.ws.write(asio::buffer(std::string(R"({"type":"ping","t":1})")));
  EXPECT_EQ(c.Read()["type"], "pong");
  // One ack: the newest frame, not the backlog.
  c.ws.write(asio::buffer(std::string(R"({"type":"ack"})")));
  json n = c.Read();
  ASSERT_EQ(n["type"], "frame");
  EXPECT_EQ(n["sequence"], 199);
}

}  // namespace
}  // namespace ocelli
