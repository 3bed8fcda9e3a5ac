#include "ocelli/cluster/transport.h"

#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <string>

#include "ocelli/util/check.h"

namespace ocelli {

void ApplyTransportOptions(zmq::socket_t& socket, const TransportOptions& o) {
  socket.set(zmq::sockopt::sndhwm, o.send_hwm);
  socket.set(zmq::sockopt::rcvhwm, o.recv_hwm);
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::heartbeat_ivl, o.zmtp_heartbeat_ms);
  socket.set(zmq::sockopt::heartbeat_timeout, o.zmtp_timeout_ms);
  socket.set(zmq::sockopt::heartbeat_ttl, o.zmtp_timeout_ms);
  socket.set(zmq::sockopt::reconnect_ivl, o.reconnect_ms);
  socket.set(zmq::sockopt::reconnect_ivl_max, o.reconnect_max_ms);
  socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(8) << 20);
}

Wakeup::Wakeup() : fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)) { OCELLI_CHECK(fd_ >= 0); }
Wakeup::~Wakeup() { ::close(fd_); }
void Wakeup::Signal() {
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t n = ::write(fd_, &one, sizeof(one));
}
void Wakeup::Drain() {
  uint64_t value;
  [[maybe_unused]] ssize_t n = ::read(fd_, &value, sizeof(value));
}

Deadline::Deadline() : fd_(::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC)) {
  OCELLI_CHECK(fd_ >= 0);
}
Deadline::~Deadline() { ::close(fd_); }
void Deadline::Set(int64_t monotonic_ns) {
  // it_value 0 would disarm the timer: a time in the past is given as 1 ns, which is.
  const int64_t at = std::max<int64_t>(monotonic_ns, 1);
  itimerspec spec{};
  spec.it_value.tv_sec = at / 1'000'000'000;
  spec.it_value.tv_nsec = at % 1'000'000'000;
  [[maybe_unused]] int rc = ::timerfd_settime(fd_, TFD_TIMER_ABSTIME, &spec, nullptr);
}
void Deadline::Drain() {
  uint64_t expirations;
  [[maybe_unused]] ssize_t n = ::read(fd_, &expirations, sizeof(expirations));
}

bool SendNoWait(zmq::socket_t& socket, const std::string& bytes) {
  try {
    return socket.send(zmq::buffer(bytes), zmq::send_flags::dontwait).has_value();
  } catch (const zmq::error_t&) {
    return false;
  }
}

bool SendToPeerNoWait(zmq::socket_t& router, const std::string& routing_id,
                      const std::string& bytes) {
  try {
    if (!router.send(zmq::buffer(routing_id),
                     zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      return false;
    }
    return router.send(zmq::buffer(bytes), zmq::send_flags::dontwait).has_value();
  } catch (const zmq::error_t&) {
    return false;  // EHOSTUNREACH: the peer is gone
  }
}

}  // namespace ocelli
