// The control app's server: HTTP + WebSocket (Boost.Beast on Asio) inside the main.
//
//   - a JSON API over a ControlBackend (docs/api.md lists every endpoint);
//   - /api/live, a WebSocket that pushes the newest 3-D frame to each browser;
//   - the built page (web/dist) as static files.
//
// Access: bound to a loopback address, anyone on the machine may use it. Bound to any
// other address, every request must carry the token printed at start-up (header
// "Authorization: Bearer TOKEN", "?token=TOKEN", or the cookie the server sets when a
// page was opened with ?token=); others get 401.
//
// Real time: Publish() is called by the tracker's thread for every frame set. It swaps
// a pointer and, at most once until the I/O thread has looked, posts a wake-up; it never
// waits for a client. Each WebSocket client has a latest-wins frame slot (a frame not
// yet sent is replaced by a newer one and counted as dropped), a bounded queue of other
// messages (drop-oldest), one write in flight, and its own rate limit (the rate the
// browser asks for, at most max_rate_hz). A stalled or vanished browser therefore
// holds at most one frame and one write, and costs the tracker nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/server/control_backend.h"
#include "ocelli/util/status.h"

namespace ocelli {

// One marker of a live frame (world mm).
struct LiveMarker {
  int64_t id = -1;
  double x_mm = 0, y_mm = 0, z_mm = 0;
  int n_cameras = 0;
  double residual_px = 0;
  bool predicted = false;
};

// The newest 3-D output of the tracker.
struct LiveFrame {
  int64_t sequence = -1;
  double time_s = 0;
  int64_t out_wall_ns = 0;  // when the tracker produced it (wall clock, for latency)
  std::vector<LiveMarker> markers;
};

struct ControlServerOptions {
  // The address to listen on; loopback (127.0.0.1, ::1) needs no token.
  std::string bind_address = "127.0.0.1";
  int port = 8080;       // 0: any free port (port() tells which)
  std::string web_root;  // folder of the built page (index.html); empty: the API only
  // The access token for non-loopback bindings; empty: a random one is made.
  std::string token;
  double max_rate_hz = 60;          // frames per second per client, at most
  size_t client_queue = 16;         // non-frame messages waiting per client (drop-oldest)
  size_t max_body_bytes = 1 << 20;  // larger request bodies get 413
  int idle_timeout_s = 60;          // an HTTP connection silent this long is closed
  std::string Validate() const;
};

struct ControlServerStats {
  int clients = 0;                 // WebSocket clients connected now
  uint64_t frames_published = 0;   // Publish() calls
  uint64_t frames_fanned_out = 0;  // frames the I/O thread serialised and offered
  uint64_t frames_sent = 0;        // frame messages written to clients (all clients)
  uint64_t frames_dropped = 0;     // replaced in a client's slot before they were sent
  uint64_t messages_dropped = 0;   // other messages dropped by full client queues
  uint64_t requests = 0;           // HTTP requests answered
  uint64_t unauthorized = 0;       // of which refused with 401
  uint64_t bad_requests = 0;       // of which refused with 400 or 413
};
nlohmann::json ToJson(const ControlServerStats& stats);

class ControlServer {
 public:
  ControlServer(const ControlServerOptions& options, std::shared_ptr<ControlBackend> backend);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Binds, listens and starts the I/O thread. Errors: bad options, address in use,
  // web_root without index.html.
  Status Start();
  void Stop();

  int port() const;                     // the bound port (after Start)
  const std::string& web_root() const;  // "" when serving the API only
  bool token_required() const;
  const std::string& token() const;
  // The page's address, with ?token= when one is needed.
  std::string url() const;

  // Any thread, never blocks: the newest frame for the browsers.
  void Publish(std::shared_ptr<const LiveFrame> frame);
  ControlServerStats stats() const;

  // Opaque; named here only so that the connection classes of the .cc can reach it.
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The frame as the WebSocket sends it (docs/api.md, "frame").
std::string LiveFrameJson(const LiveFrame& frame);

}  // namespace ocelli
