#include "ocelli/cluster/node_registry.h"

#include <algorithm>

namespace ocelli {

NodeRegistry::NodeRegistry(int64_t offline_after_ns, std::string calibration_hash)
    : offline_after_ns_(offline_after_ns), calibration_hash_(std::move(calibration_hash)) {}

NodeRegistry::Registration NodeRegistry::Register(const std::string& routing_id, NodeId id,
                                                  const RegisterMsg& reg, const std::string& user,
                                                  int64_t now_mono, int64_t now_wall) {
  Registration r = [&] {
    Registration out;
    if (id.value <= kMainNodeId) {
      out.reason = "node id must be >= 1";
      return out;
    }
    if (!user.empty()) {
      // A key registers only its own node id: node 3's key must not pose as node 1.
      const auto bound_key = key_of_node_.find(id.value);
      const auto bound_id = node_of_key_.find(user);
      if (bound_id != node_of_key_.end() && bound_id->second != id.value) {
        out.reason = "key '" + user + "' belongs to node " + std::to_string(bound_id->second);
        return out;
      }
      if (bound_key != key_of_node_.end() && bound_key->second != user) {
        out.reason = "node " + std::to_string(id.value) + " registers with another key";
        return out;
      }
      if (bindings_from_config_ && bound_key == key_of_node_.end()) {
        out.reason = "node " + std::to_string(id.value) + " is not in the main's node_keys";
        return out;
      }
    }
    // Another rig: the node is told that, not the main's hash (which is all a peer
    // would need to claim the right rig).
    if (!calibration_hash_.empty() && !reg.calibration_hash.empty() &&
        reg.calibration_hash != calibration_hash_) {
      out.reason =
          "calibration hash " + reg.calibration_hash + " is not the main's (different rig files)";
      return out;
    }
    // Two nodes with one id would take the id from each other at every registration. A
    // restarted node comes on a new connection too, but its old one has been silent since
    // the process died (longer than half offline_after: a start takes that at least); a
    // second node's twin is still heard.
    const auto current = routing_id_of_node_.find(id.value);
    const auto known = nodes_.find(id.value);
    if (current != routing_id_of_node_.end() && current->second != routing_id &&
        known != nodes_.end() && known->second.state.online &&
        now_mono - known->second.last_seen_mono_ns < offline_after_ns_ / 2) {
      out.reason = "node " + std::to_string(id.value) +
                   " is online on another connection (two nodes with one id?)";
      return out;
    }
    for (const auto& [other_id, other] : nodes_) {
      if (other_id == id.value || !other.state.online) continue;
      for (const CameraInfo& c : other.state.cameras) {
        for (const CameraInfo& mine : reg.cameras) {
          if (c.camera_id == mine.camera_id) {
            out.reason = "camera " + std::to_string(c.camera_id.value) +
                         " already belongs to online node " + std::to_string(other_id);
            return out;
          }
        }
      }
    }
    // A restarted node arrives on a new connection: forget the old one.
    auto old = routing_id_of_node_.find(id.value);
    if (old != routing_id_of_node_.end() && old->second != routing_id) {
      node_of_routing_id_.erase(old->second);
    }
    routing_id_of_node_[id.value] = routing_id;
    node_of_routing_id_[routing_id] = id.value;
    Entry& e = nodes_[id.value];
    NodeState& node = e.state;
    out.accepted = true;
    out.came_online = !node.online;
    node.node_id = id;
    node.cameras = reg.cameras;
    node.software_version = reg.software_version;
    node.calibration_hash = reg.calibration_hash;
    node.registered_wall_ns = now_wall;
    node.last_seen_wall_ns = now_wall;
    ++node.registrations;
    node.online = true;
    if (!node.offline_periods.empty() && node.offline_periods.back().to_wall_ns == 0) {
      node.offline_periods.back().to_wall_ns = now_wall;
    }
    e.last_seen_mono_ns = now_mono;
    if (!user.empty() && !bindings_from_config_) {
      key_of_node_[id.value] = user;
      node_of_key_[user] = id.value;
    }
    return out;
  }();
  // The node's key as its status shows it: only an accepted registration's (a refused
  // key posing as the node must not take its place there).
  auto it = nodes_.find(id.value);
  if (r.accepted && !user.empty() && it != nodes_.end()) it->second.state.user = user;
  return r;
}

void NodeRegistry::SetKeyBindings(std::map<int64_t, std::string> key_of_node) {
  bindings_from_config_ = !key_of_node.empty();
  key_of_node_ = std::move(key_of_node);
  node_of_key_.clear();
  for (const auto& [id, key] : key_of_node_) node_of_key_[key] = id;
}

NodeId NodeRegistry::NodeOf(const std::string& routing_id) const {
  auto it = node_of_routing_id_.find(routing_id);
  return it == node_of_routing_id_.end() ? NodeId() : NodeId(it->second);
}

const NodeState* NodeRegistry::Find(NodeId id) const {
  auto it = nodes_.find(id.value);
  return it == nodes_.end() ? nullptr : &it->second.state;
}

void NodeRegistry::Seen(NodeId id, int64_t now_mono, int64_t now_wall) {
  Entry& e = nodes_[id.value];
  ++e.state.messages;
  e.state.last_seen_wall_ns = now_wall;
  e.last_seen_mono_ns = now_mono;
}

bool NodeRegistry::HasCamera(NodeId id, CameraId camera) const {
  const NodeState* node = Find(id);
  return node != nullptr && std::any_of(node->cameras.begin(), node->cameras.end(),
                                        [&](const CameraInfo& c) { return c.camera_id == camera; });
}

void NodeRegistry::CountObservations(NodeId id) { ++nodes_[id.value].state.observations; }

void NodeRegistry::SetReportedStatus(NodeId id, const StatusMsg& status) {
  nodes_[id.value].state.last_status = status;
}

uint64_t NodeRegistry::CountRejected(NodeId id) { return ++nodes_[id.value].state.rejected; }

void NodeRegistry::CountSendDrop(NodeId id) {
  auto it = nodes_.find(id.value);
  if (it != nodes_.end()) ++it->second.state.send_drops;
}

bool NodeRegistry::ShouldAskToReregister(const std::string& routing_id, int64_t now_mono) {
  auto [it, first] = reregister_asked_mono_ns_.try_emplace(routing_id, now_mono);
  const bool ask = first || now_mono - it->second > kReregisterIntervalNs;
  if (ask) it->second = now_mono;
  if (reregister_asked_mono_ns_.size() > kMaxRememberedUnknownPeers) {
    reregister_asked_mono_ns_.clear();
  }
  return ask;
}

std::vector<NodeRegistry::WentOffline> NodeRegistry::MarkSilentOffline(int64_t now_mono,
                                                                       int64_t now_wall,
                                                                       int64_t next_sequence) {
  std::vector<WentOffline> out;
  for (auto& [id, e] : nodes_) {
    NodeState& node = e.state;
    if (!node.online) continue;
    const int64_t silent = now_mono - e.last_seen_mono_ns;
    if (silent <= offline_after_ns_) continue;
    node.online = false;
    OfflinePeriod gap;
    gap.from_wall_ns = now_wall;
    gap.first_missed_sequence = next_sequence;
    node.offline_periods.push_back(gap);
    if (node.offline_periods.size() > kMaxOfflinePeriods) {
      node.offline_periods.erase(node.offline_periods.begin());
    }
    auto r = routing_id_of_node_.find(id);
    if (r != routing_id_of_node_.end()) {
      node_of_routing_id_.erase(r->second);
      routing_id_of_node_.erase(r);
    }
    WentOffline w;
    w.node_id = node.node_id;
    w.silent_ns = silent;
    for (const CameraInfo& c : node.cameras) w.cameras.push_back(c.camera_id);
    out.push_back(std::move(w));
  }
  return out;
}

void NodeRegistry::CountMissed(const AssembledSet& s) {
  for (auto& [id, e] : nodes_) {
    NodeState& node = e.state;
    if (node.online || node.offline_periods.empty()) continue;
    const bool missed =
        std::any_of(node.cameras.begin(), node.cameras.end(), [&](const CameraInfo& ci) {
          return std::binary_search(s.missing.begin(), s.missing.end(), ci.camera_id) ||
                 std::none_of(
                     s.frame_set.cameras.begin(), s.frame_set.cameras.end(),
                     [&](const CameraObservations& o) { return o.camera_id == ci.camera_id; });
        });
    if (missed) ++node.offline_periods.back().frame_sets_missed;
  }
}

std::vector<CameraId> NodeRegistry::OnlineCameras() const {
  std::vector<CameraId> out;
  for (const auto& [id, e] : nodes_) {
    if (!e.state.online) continue;
    for (const CameraInfo& c : e.state.cameras) out.push_back(c.camera_id);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<NodeRegistry::Route> NodeRegistry::OnlineRoutes() const {
  std::vector<Route> out;
  for (const auto& [id, routing_id] : routing_id_of_node_) {
    auto n = nodes_.find(id);
    if (n != nodes_.end() && n->second.state.online) out.push_back({NodeId(id), routing_id});
  }
  return out;
}

std::vector<NodeState> NodeRegistry::Snapshot() const {
  std::vector<NodeState> out;
  out.reserve(nodes_.size());
  for (const auto& [id, e] : nodes_) out.push_back(e.state);
  return out;
}

}  // namespace ocelli
