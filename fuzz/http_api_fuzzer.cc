// The control app's HTTP API (server/control_server.h): the input is what a browser or
// any program on the network sends to the main's port, bytes of HTTP/1.1 (one request
// or several, a WebSocket upgrade, garbage). The server's request handling lives inside
// Boost.Beast's connection objects, so the input goes through a real loopback socket to
// a server started once per process on 127.0.0.1 (never on a network: so no token is
// asked, and the token checks are left to server/control_server_test). The backend answers like the
// main's (validates what it is given, errors as Status) without a cluster behind it: the target is
// the server's parsing, routing, token and size checks, and the JSON it hands on. A finding is a
// crash or sanitizer report in the server, or a connection the server never answers or closes (10
// s).
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>

#include "fuzz_input.h"
#include "ocelli/server/control_server.h"

namespace {

using nlohmann::json;
using ocelli::Result;
using ocelli::Status;

class Backend : public ocelli::ControlBackend {
 public:
  json StatusJson() override { return {{"run", {{"state", "running"}}}, {"nodes", json::array()}}; }
  json RigJson() override { return {{"cameras", json::array({{{"id", 0}}})}}; }
  json ParametersJson() override {
    std::lock_guard<std::mutex> lock(mutex_);
    return {{"values", values_}};
  }
  Result<json> SetParameters(const json& values) override {
    if (!values.is_object()) return Status::InvalidArgument("parameters: expected an object");
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = values.begin(); it != values.end(); ++it) {
      if (!it.value().is_number()) return Status::InvalidArgument("bad parameter " + it.key());
      if (values_.size() < 64) values_[it.key()] = it.value();
    }
    return json{{"sent", values}};
  }
  Result<json> SetCameraSettings(int64_t camera, const json& s) override {
    if (camera != 0) return Status::NotFound("no camera " + std::to_string(camera));
    if (!s.is_object()) return Status::InvalidArgument("settings: expected an object");
    return json{{"camera", camera}, {"sent", s}};
  }
  Result<json> RunAction(const std::string& a) override {
    return Status::InvalidArgument("no action " + a);  // never "stop": the server stays up
  }
  Result<json> StartRecording(const std::string& name) override {
    return Status::Unavailable("not recording in the fuzzer: " + name);
  }
  Result<json> StopRecording() override { return Status::Unavailable("none active"); }
  json RecordingsJson() override { return {{"recordings", json::array()}}; }
  Result<ocelli::DownloadFile> RecordingFile(const std::string& name,
                                             const std::string& f) override {
    return Status::NotFound("no " + name + "." + f);
  }
  Result<ocelli::ImageBytes> Thumbnail(int64_t) override {
    return ocelli::ImageBytes{"image/png", "PNG", 1};
  }
  Result<json> CameraView(int64_t camera) override { return json{{"camera", camera}}; }
  json CalibrationJson() override { return {{"job", nullptr}}; }
  Result<json> CalibrationAction(const std::string& a, const json& body) override {
    return Status::NotFound("no action " + a + " (" + body.dump().substr(0, 64) + ")");
  }

 private:
  std::mutex mutex_;
  json values_ = {{"threshold", 40}};
};

int Port() {
  static ocelli::ControlServer* server = [] {
    ocelli::ControlServerOptions o;
    o.bind_address = "127.0.0.1";
    o.port = 0;
    o.idle_timeout_s = 5;
    auto* s = new ocelli::ControlServer(o, std::make_shared<Backend>());
    if (Status st = s->Start(); !st.ok()) {
      std::fprintf(stderr, "http_api_fuzzer: %s\n", st.message().c_str());
      std::abort();
    }
    return s;
  }();
  return server->port();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const int port = Port();
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) std::abort();
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    std::perror("http_api_fuzzer: connect");
    std::abort();
  }
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  size_t sent = 0;
  while (sent < size) {
    const ssize_t n = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server closed early (a refused request): fine
    sent += static_cast<size_t>(n);
  }
  shutdown(fd, SHUT_WR);
  char buf[4096];
  for (;;) {
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) {
        std::fprintf(stderr, "http_api_fuzzer: no answer and no close within 10 s\n");
        std::abort();
      }
      break;  // reset by the server: fine
    }
  }
  close(fd);
  return 0;
}
