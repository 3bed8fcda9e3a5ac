// Typed identifiers with an invalid sentinel, so a camera id cannot be passed where a
// track id is expected.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <ostream>

namespace ocelli {

template <typename Tag>
struct TypedId {
  using value_type = int64_t;
  static constexpr value_type kInvalidValue = -1;

  constexpr TypedId() = default;
  constexpr explicit TypedId(value_type v) : value(v) {}
  static constexpr TypedId Invalid() { return TypedId(); }

  constexpr bool valid() const { return value != kInvalidValue; }
  constexpr auto operator<=>(const TypedId&) const = default;

  value_type value = kInvalidValue;
};

template <typename Tag>
std::ostream& operator<<(std::ostream& os, TypedId<Tag> id) {
  return id.valid() ? (os << id.value) : (os << "invalid");
}

struct CameraIdTag {};
struct NodeIdTag {};
struct Track2dIdTag {};
struct MarkerIdTag {};  // a 3-D track, i.e. a physical marker as the tracker knows it

using CameraId = TypedId<CameraIdTag>;
using NodeId = TypedId<NodeIdTag>;
using Track2dId = TypedId<Track2dIdTag>;
using MarkerId = TypedId<MarkerIdTag>;

}  // namespace ocelli

template <typename Tag>
struct std::hash<ocelli::TypedId<Tag>> {
  size_t operator()(ocelli::TypedId<Tag> id) const noexcept {
    return std::hash<int64_t>()(id.value);
  }
};
