// Logs of what peers do (refused keys, refused registrations) without letting a peer
// flood the log: the first event of a kind is said at once, later ones at most once per
// interval, with how many there were since.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace ocelli {

class LogLimiter {
 public:
  explicit LogLimiter(int64_t interval_ns = 10'000'000'000, size_t max_kinds = 1024)
      : interval_ns_(interval_ns), max_kinds_(max_kinds) {}

  // An event of `kind` at `now_ns`: the number of events of the kind since it was last
  // said (this one included; 1 the first time) when it should be said now, nothing when
  // it is only counted.
  std::optional<uint64_t> Admit(const std::string& kind, int64_t now_ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = kinds_.find(kind);
    if (it == kinds_.end()) {
      // Bounded memory: kinds chosen by a peer (its address) must not grow without end.
      if (kinds_.size() >= max_kinds_) kinds_.clear();
      kinds_[kind] = {now_ns, 0};
      return 1;
    }
    Kind& k = it->second;
    ++k.unsaid;
    if (now_ns - k.said_ns < interval_ns_) return std::nullopt;
    const uint64_t n = k.unsaid;
    k = {now_ns, 0};
    return n;
  }

 private:
  struct Kind {
    int64_t said_ns = 0;
    uint64_t unsaid = 0;
  };
  const int64_t interval_ns_;
  const size_t max_kinds_;
  std::mutex mutex_;
  std::map<std::string, Kind> kinds_;
};

}  // namespace ocelli
