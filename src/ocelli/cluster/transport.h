// ZeroMQ plumbing shared by the node and the main (socket patterns: docs/protocol.md).
//
// One connection per node: the main binds a ROUTER, every node connects a DEALER. All
// traffic, both ways, is one-frame messages (a serialised Envelope) on that connection.
// Every socket has bounded high-water marks and is written with DONTWAIT, so a slow or
// dead peer costs a counted drop, never a blocked thread or growing memory.
#pragma once

#include <cstdint>
#include <string>
#include <zmq.hpp>

namespace ocelli {

struct TransportOptions {
  // ZeroMQ high-water marks (messages queued per peer in each direction). Default 1000.
  int send_hwm = 1000;
  int recv_hwm = 1000;
  // ZMTP heartbeats, so a half-open TCP connection (peer host gone) is noticed and
  // ZeroMQ reconnects: interval, and time without traffic after which it gives up, ms.
  int zmtp_heartbeat_ms = 250;
  int zmtp_timeout_ms = 1500;
  // Reconnect interval of a node's DEALER, ms (ZeroMQ reconnects by itself).
  int reconnect_ms = 100;
  int reconnect_max_ms = 500;
};

// Applies the options common to both sides (HWMs, linger 0, ZMTP heartbeats).
void ApplyTransportOptions(zmq::socket_t& socket, const TransportOptions& options);

// An eventfd that other threads signal to wake a thread polling ZeroMQ sockets (zmq_poll
// takes plain file descriptors too): lets a worker hand over outgoing messages without
// the I/O thread busy-polling.
class Wakeup {
 public:
  Wakeup();
  ~Wakeup();
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;
  void Signal();
  void Drain();
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

// A timerfd on the monotonic clock (steady_clock's, MonotonicNs): the I/O thread polls
// it with its sockets to wake at a time with ns resolution, where zmq_poll's own timeout
// has ms (a sub-ms wait would otherwise be a busy poll: at 1,000 triggers/s, every wait).
class Deadline {
 public:
  Deadline();
  ~Deadline();
  Deadline(const Deadline&) = delete;
  Deadline& operator=(const Deadline&) = delete;
  // Fires (fd readable) at `monotonic_ns`; at once when that is past. Replaces the last.
  void Set(int64_t monotonic_ns);
  void Drain();
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

// Sends one frame without blocking. False (and no exception) when the peer's queue is
// full (EAGAIN) or the peer is gone (EHOSTUNREACH, ROUTER_MANDATORY).
bool SendNoWait(zmq::socket_t& socket, const std::string& bytes);
bool SendToPeerNoWait(zmq::socket_t& router, const std::string& routing_id,
                      const std::string& bytes);

}  // namespace ocelli
