// CURVE security for the cluster (ZeroMQ's CurveZMQ: Curve25519 key exchange, then
// authenticated encryption of every frame; RFC 26/CurveZMQ, RFC 27/ZAP).
//
// Every node and the main own a key pair. The main accepts a connection only if the
// node's public key is on its allow-list: a ZAP handler (RFC 27) in the main's ZeroMQ
// context answers each handshake, refuses unknown keys with 400 and logs them. A node
// knows the main's public key, so it cannot be fooled by another server either.
//
// Files (`ocelli keys --out DIR --name N` writes both):
//   DIR/N.key   public-key = "<40 Z85 chars>" / secret-key = "<40 Z85 chars>", mode 0600
//   DIR/N.pub   public-key = "<40 Z85 chars>"
// An allow-list is a directory of *.pub files (the name is the file's stem) or a text
// file with one `name <Z85 public key>` per line ('#' starts a comment).
//
// Plaintext (no CURVE) needs an explicit `insecure` flag and is accepted only on
// loopback endpoints (tcp://127.x.x.x, tcp://localhost, tcp://[::1], ipc://, inproc://).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "ocelli/util/log_limiter.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct CurveKeyPair {
  std::string public_z85;  // 40 characters
  std::string secret_z85;  // 40 characters
};

struct AllowedKey {
  std::string name;
  std::string public_z85;
};

Result<CurveKeyPair> GenerateCurveKeyPair();
// Writes DIR/NAME.key (mode 0600, created so that it is never readable by others) and
// DIR/NAME.pub; refuses to overwrite an existing NAME.key.
Status WriteKeyPair(const std::string& dir, const std::string& name, const CurveKeyPair& keys);
// Reads NAME.key (both keys; checks that the public key belongs to the secret key).
Result<CurveKeyPair> ReadKeyPair(const std::string& path);
// Reads the public key of a .pub or .key file.
Result<std::string> ReadPublicKey(const std::string& path);
Result<std::vector<AllowedKey>> ReadAllowList(const std::string& path);

// True for tcp://127.*, tcp://localhost, tcp://[::1], ipc://, inproc://.
bool IsLoopbackEndpoint(const std::string& endpoint);
// Ok, or why `endpoint` may not be used: plaintext off loopback is refused.
Status CheckEndpointSecurity(const std::string& endpoint, bool insecure);

// The server side of CURVE: a ZAP handler with an allow-list. Create it before binding
// any CURVE socket in `context`; poll socket() from the thread that owns it and call
// HandleRequest() when it is readable.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& context, std::vector<AllowedKey> allowed);
  zmq::socket_t& socket() { return socket_; }
  void HandleRequest();

  uint64_t accepted() const { return accepted_.load(); }
  uint64_t refused() const { return refused_.load(); }
  // The last few refusals, "<address> key <Z85>", for status.
  std::vector<std::string> recent_refusals() const;

 private:
  zmq::socket_t socket_;
  std::vector<AllowedKey> allowed_;
  std::atomic<uint64_t> accepted_{0};
  std::atomic<uint64_t> refused_{0};
  mutable std::mutex mutex_;
  std::vector<std::string> recent_refusals_;
  LogLimiter log_;
};

// Applies CURVE server options (the main's key pair) to a socket before bind.
void MakeCurveServer(zmq::socket_t& socket, const CurveKeyPair& keys);
// Applies CURVE client options (own key pair, the main's public key) before connect.
void MakeCurveClient(zmq::socket_t& socket, const CurveKeyPair& keys,
                     const std::string& server_public_z85);

}  // namespace ocelli
