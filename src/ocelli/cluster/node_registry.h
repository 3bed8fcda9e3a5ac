// The main's book of camera nodes, without sockets: who registered on which connection
// (ZeroMQ routing id), which cameras are online, when each node was last heard from,
// its offline periods and its counters. Every call takes the time as an argument, so
// the main's I/O thread and a test with a fake clock drive it alike. It logs and sends
// nothing; the caller does, from what the calls return. Not thread-safe (the main
// guards it with its mutex).
//
// Rules:
//   - A registration is refused for a node id below 1 (0 is the main), a calibration
//     hash other than the main's (when both are set), or a camera that already belongs
//     to another online node. Otherwise the node is online on that connection; a node
//     registering again on a new connection (it restarted) loses the old one.
//   - A node silent for longer than `offline_after_ns` goes offline: its connection is
//     forgotten (messages on it are from an unknown peer until it registers again) and
//     an offline period opens, closed by its next registration. Frame sets assembled
//     while it is offline without its cameras are counted in that period.
//   - An unknown peer is asked to register again at most every kReregisterIntervalNs.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ocelli/cluster/assembler.h"
#include "ocelli/cluster/messages.h"
#include "ocelli/util/ids.h"

namespace ocelli {

struct OfflinePeriod {
  int64_t from_wall_ns = 0;
  int64_t to_wall_ns = 0;  // 0: still offline
  int64_t first_missed_sequence = -1;
  int64_t frame_sets_missed = 0;  // frame sets assembled without this node
};

struct NodeState {
  NodeId node_id;
  bool online = false;
  std::vector<CameraInfo> cameras;
  std::string software_version;
  std::string calibration_hash;
  std::string user;  // the allow-list name of its CURVE key
  int64_t registered_wall_ns = 0;
  int64_t last_seen_wall_ns = 0;
  uint64_t registrations = 0;
  uint64_t messages = 0;
  uint64_t observations = 0;
  uint64_t rejected = 0;                       // malformed or invalid messages from it
  uint64_t send_drops = 0;                     // messages to it that ZeroMQ refused
  StatusMsg last_status;                       // what the node reported about itself
  std::vector<OfflinePeriod> offline_periods;  // the gaps, newest last (at most 16)
};

// Offline periods kept per node: enough to see a flapping node, bounded for a node
// that flaps for days.
constexpr size_t kMaxOfflinePeriods = 16;
// At most one "register again" per unknown connection in this time: an unknown node
// sends a heartbeat every heartbeat_ms and should not get an answer to each.
constexpr int64_t kReregisterIntervalNs = 200'000'000;
// Unknown connections remembered for that throttle; past it the memory is cleared (a
// peer opening connection after connection must not grow it without bound).
constexpr size_t kMaxRememberedUnknownPeers = 1024;

class NodeRegistry {
 public:
  NodeRegistry(int64_t offline_after_ns, std::string calibration_hash);

  // Which CURVE key (its allow-list name) may register which node id. Given (the main's
  // config `node_keys`), a key registers only its own id and an id only with its key;
  // empty, an id is bound to the first key it registers with and a key to the first id,
  // for the main's lifetime. Plaintext registrations (no key) are not bound.
  void SetKeyBindings(std::map<int64_t, std::string> key_of_node);

  struct Registration {
    bool accepted = false;
    std::string reason;        // why it was refused
    bool came_online = false;  // accepted and was not online before
  };
  // A RegisterMsg from node `id` on connection `routing_id`. `user` (the CURVE key's
  // allow-list name, may be empty) is recorded as the node's when it is accepted.
  // Refused: a key bound to another id or an id bound to another key, an id online on
  // another connection heard within the last half of offline_after (two nodes with one
  // id; a restarted node's old connection is silent), cameras of another online node,
  // another rig. Reasons never
  // hold what a refused peer would need to pass (the main's calibration hash).
  Registration Register(const std::string& routing_id, NodeId id, const RegisterMsg& reg,
                        const std::string& user, int64_t now_mono_ns, int64_t now_wall_ns);

  // The node registered on this connection, if any (invalid id otherwise).
  NodeId NodeOf(const std::string& routing_id) const;
  // Any message from a registered node: counts it and resets its silence.
  void Seen(NodeId id, int64_t now_mono_ns, int64_t now_wall_ns);
  // Whether `camera` is one the node registered (false for an unknown node).
  bool HasCamera(NodeId id, CameraId camera) const;
  void CountObservations(NodeId id);
  void SetReportedStatus(NodeId id, const StatusMsg& status);
  // A malformed or invalid message from a registered node; returns its count so far.
  uint64_t CountRejected(NodeId id);
  void CountSendDrop(NodeId id);
  // Whether to ask an unknown connection to register again now (see kReregisterIntervalNs).
  bool ShouldAskToReregister(const std::string& routing_id, int64_t now_mono_ns);

  struct WentOffline {
    NodeId node_id;
    std::vector<CameraId> cameras;
    int64_t silent_ns = 0;
  };
  // Marks the nodes silent for longer than offline_after_ns offline; `next_sequence` is
  // the first frame set they miss.
  std::vector<WentOffline> MarkSilentOffline(int64_t now_mono_ns, int64_t now_wall_ns,
                                             int64_t next_sequence);
  // Counts a released frame set against the open offline period of every offline node
  // whose cameras it lacks.
  void CountMissed(const AssembledSet& set);

  // The cameras of the online nodes, sorted.
  std::vector<CameraId> OnlineCameras() const;
  struct Route {
    NodeId node_id;
    std::string routing_id;
  };
  // Every online node with its connection, by node id.
  std::vector<Route> OnlineRoutes() const;
  // Every node ever registered, by node id.
  std::vector<NodeState> Snapshot() const;
  const NodeState* Find(NodeId id) const;

 private:
  struct Entry {
    NodeState state;
    int64_t last_seen_mono_ns = 0;
  };

  int64_t offline_after_ns_;
  std::string calibration_hash_;
  std::map<int64_t, Entry> nodes_;                     // by node id
  std::map<std::string, int64_t> node_of_routing_id_;  // current connections
  std::map<int64_t, std::string> routing_id_of_node_;
  std::map<std::string, int64_t> reregister_asked_mono_ns_;
  bool bindings_from_config_ = false;
  std::map<int64_t, std::string> key_of_node_;  // node id -> key name
  std::map<std::string, int64_t> node_of_key_;
};

}  // namespace ocelli
