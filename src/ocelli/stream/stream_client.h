// A subscriber to the live stream (what `ocelli stream listen` runs; a C++ program can use
// it as it is, or read docs/stream.md and proto/stream.proto and write its own).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <zmq.hpp>

#include "ocelli/cluster/security.h"
#include "ocelli/stream/stream_encoding.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct StreamClientOptions {
  std::string endpoint;  // tcp://HOST:PORT of the main's protobuf or JSON stream
  bool json = false;     // the endpoint is the JSON one
  // CURVE: this subscriber's key pair (on the main's stream.allowed_keys) and the main's
  // public key. Empty: plaintext (loopback).
  CurveKeyPair keys;
  std::string server_public_z85;
};

class StreamClient {
 public:
  static Result<std::unique_ptr<StreamClient>> Connect(const StreamClientOptions& options);
  // The next frame set; nullopt when none came within `timeout_ms`. A message that does
  // not decode is an error (the stream goes on).
  Result<std::optional<StreamFrameData>> Receive(int timeout_ms);

 private:
  StreamClient(const StreamClientOptions& options);
  StreamClientOptions options_;
  zmq::context_t context_{1};
  zmq::socket_t socket_;
};

}  // namespace ocelli
