// The live stream to other programs (docs/stream.md): every frame set's markers and
// bodies, published by the main as it tracks.
//
//   protobuf endpoint   ZeroMQ PUB, one StreamFrame (proto/stream.proto) per message
//   JSON endpoint       ZeroMQ PUB, the same fields as one JSON object per message
//   OSC target          UDP, one OSC bundle per frame set (liblo)
//
// The tracker only copies the frame set into a bounded queue (Publish never blocks and
// never waits for a subscriber); a thread of its own encodes and sends. A subscriber that
// reads too slowly loses messages at its ZeroMQ high-water mark, a full queue drops the
// oldest frame set and counts it: the tracker never slows down for a client.
//
// Security as for the nodes (cluster/security.h): CURVE with the main's key pair and an
// allow-list of subscriber keys; plaintext only when `insecure` and only on loopback.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/cluster/assembler.h"
#include "ocelli/cluster/security.h"
#include "ocelli/stream/stream_encoding.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct LiveStreamOptions {
  // Endpoints to bind, e.g. tcp://127.0.0.1:7201 (a port of `*` or 0: any free port,
  // endpoints() says which). Empty: that encoding is off.
  std::string protobuf_endpoint;
  std::string json_endpoint;
  // OSC over UDP: "HOST:PORT" to send to. Empty: off.
  std::string osc_target;
  bool insecure = false;
  CurveKeyPair keys;                            // the server's (the main's) key pair
  std::vector<AllowedKey> allowed_subscribers;  // CURVE: who may subscribe
  size_t queue_frames = 256;                    // frame sets waiting to be sent (drop-oldest)
  int send_hwm = 1000;  // messages queued per subscriber before it loses some
  bool enabled() const {
    return !protobuf_endpoint.empty() || !json_endpoint.empty() || !osc_target.empty();
  }
  // "" if usable, else what is wrong (plaintext off loopback, an OSC target without a
  // port, ...).
  std::string Validate() const;
};

struct LiveStreamStats {
  uint64_t published = 0;              // frame sets sent
  uint64_t dropped = 0;                // frame sets dropped because the queue was full
  int subscribers = 0;                 // connected ZeroMQ subscribers (both endpoints)
  uint64_t refused = 0;                // CURVE handshakes refused (unknown keys)
  uint64_t osc_send_errors = 0;        // OSC datagrams that could not be sent
  std::vector<std::string> endpoints;  // as bound: tcp://127.0.0.1:PORT, osc.udp://HOST:PORT
};

nlohmann::json ToJson(const LiveStreamStats& stats);

// What the stream says about an assembled frame set and what the tracker made of it.
StreamFrameData StreamFrameOf(const AssembledSet& set, const TrackedSet& tracked);

class LiveStream {
 public:
  // Binds the endpoints and starts the sending thread; an endpoint that cannot be bound
  // is an error naming it.
  static Result<std::unique_ptr<LiveStream>> Start(const LiveStreamOptions& options);
  ~LiveStream();  // Close()
  LiveStream(const LiveStream&) = delete;
  LiveStream& operator=(const LiveStream&) = delete;

  // Queues a frame set; never blocks.
  void Publish(StreamFrameData frame);
  LiveStreamStats stats() const;
  // Sends what is queued (for up to 100 ms), closes the endpoints and returns the final
  // figures. Publish after Close is ignored.
  LiveStreamStats Close();
  // The bound endpoints (ports resolved), protobuf first, then JSON, then OSC.
  std::vector<std::string> endpoints() const;

  struct Impl;

 private:
  explicit LiveStream(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ocelli
