// Integers read from JSON a user or a peer sent (the live stream, the control app's
// API). nlohmann's get<int>() converts without a check: 1e42 becomes undefined
// behaviour (found by fuzz/stream_frame_fuzzer), 2^40 a silent wrap that can pass a
// range check. These accept a JSON integer inside T's range and [lo, hi], nothing else
// (not 3.0, not "3").
#pragma once

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace ocelli {

template <typename T>
bool JsonToInteger(const nlohmann::json& v, T* out, T lo = std::numeric_limits<T>::min(),
                   T hi = std::numeric_limits<T>::max()) {
  static_assert(std::is_integral_v<T>);
  if (v.is_number_unsigned()) {
    const uint64_t u = v.get<uint64_t>();
    if (std::cmp_less(u, lo) || std::cmp_greater(u, hi)) return false;
    *out = static_cast<T>(u);
    return true;
  }
  if (v.is_number_integer()) {
    const int64_t i = v.get<int64_t>();
    if (std::cmp_less(i, lo) || std::cmp_greater(i, hi)) return false;
    *out = static_cast<T>(i);
    return true;
  }
  return false;
}

// The integer at `key` of the object `j` (`fallback` when absent); std::invalid_argument
// naming the key otherwise, for readers that report one error per message.
template <typename T>
T JsonIntegerAt(const nlohmann::json& j, const char* key, T fallback,
                T lo = std::numeric_limits<T>::min(), T hi = std::numeric_limits<T>::max()) {
  if (!j.is_object() || !j.contains(key)) return fallback;
  T out{};
  if (!JsonToInteger(j.at(key), &out, lo, hi)) {
    throw std::invalid_argument(std::string(key) + ": expected an integer in " +
                                std::to_string(lo) + ".." + std::to_string(hi));
  }
  return out;
}

}  // namespace ocelli
