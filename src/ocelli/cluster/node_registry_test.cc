// NodeRegistry without sockets, on a fake clock: registration and its refusals, a node
// restarting on a new connection, silence making a node offline, offline periods.
#include "ocelli/cluster/node_registry.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

constexpr int64_t kOfflineAfterNs = 500'000'000;  // the main's default, 500 ms
constexpr int64_t kT0 = 1'000'000'000'000;        // fake monotonic start
constexpr int64_t kWall0 = 1'700'000'000'000'000'000;

RegisterMsg Reg(std::vector<int64_t> cameras, std::string hash = "") {
  RegisterMsg r;
  for (int64_t c : cameras) r.cameras.push_back({CameraId(c), 640, 480});
  r.software_version = "test";
  r.calibration_hash = std::move(hash);
  return r;
}

TEST(NodeRegistry, RegisterMakesTheNodeOnlineOnItsConnection) {
  NodeRegistry reg(kOfflineAfterNs, "abc");
  const auto r = reg.Register("conn-a", NodeId(2), Reg({3, 1}, "abc"), "alice", kT0, kWall0);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_TRUE(r.came_online);
  EXPECT_EQ(reg.NodeOf("conn-a"), NodeId(2));
  EXPECT_FALSE(reg.NodeOf("conn-b").valid());
  EXPECT_EQ(reg.OnlineCameras(), (std::vector<CameraId>{CameraId(1), CameraId(3)}));
  ASSERT_EQ(reg.OnlineRoutes().size(), 1u);
  EXPECT_EQ(reg.OnlineRoutes()[0].routing_id, "conn-a");
  EXPECT_TRUE(reg.HasCamera(NodeId(2), CameraId(3)));
  EXPECT_FALSE(reg.HasCamera(NodeId(2), CameraId(2)));
  const std::vector<NodeState> nodes = reg.Snapshot();
  ASSERT_EQ(nodes.size(), 1u);
  EXPECT_EQ(nodes[0].node_id, NodeId(2));
  EXPECT_TRUE(nodes[0].online);
  EXPECT_EQ(nodes[0].user, "alice");
  EXPECT_EQ(nodes[0].registrations, 1u);
  EXPECT_EQ(nodes[0].registered_wall_ns, kWall0);
  EXPECT_EQ(nodes[0].last_seen_wall_ns, kWall0);
  EXPECT_TRUE(nodes[0].offline_periods.empty());
}

TEST(NodeRegistry, RefusesTheMainsIdAnotherRigAndTakenCameras) {
  NodeRegistry reg(kOfflineAfterNs, "abc");
  EXPECT_FALSE(reg.Register("c0", NodeId(0), Reg({1}), "", kT0, kWall0).accepted);
  const auto other_rig = reg.Register("c1", NodeId(1), Reg({1}, "xyz"), "", kT0, kWall0);
  EXPECT_FALSE(other_rig.accepted);
  EXPECT_NE(other_rig.reason.find("calibration hash"), std::string::npos) << other_rig.reason;
  // A node without a hash is not checked.
  EXPECT_TRUE(reg.Register("c1", NodeId(1), Reg({1}), "", kT0, kWall0).accepted);
  const auto taken = reg.Register("c2", NodeId(2), Reg({5, 1}), "", kT0, kWall0);
  EXPECT_FALSE(taken.accepted);
  EXPECT_NE(taken.reason.find("camera 1"), std::string::npos) << taken.reason;
  EXPECT_FALSE(reg.NodeOf("c2").valid());
  EXPECT_EQ(reg.Snapshot().size(), 1u);  // refused nodes leave no trace
}

TEST(NodeRegistry, ReregisteringOnTheSameConnectionKeepsItOnline) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("a", NodeId(1), Reg({1}), "", kT0, kWall0).accepted);
  const auto again = reg.Register("a", NodeId(1), Reg({1, 2}), "", kT0 + 10, kWall0 + 10);
  EXPECT_TRUE(again.accepted);
  EXPECT_FALSE(again.came_online);
  const NodeState* n = reg.Find(NodeId(1));
  ASSERT_NE(n, nullptr);
  EXPECT_EQ(n->registrations, 2u);
  EXPECT_EQ(n->cameras.size(), 2u);  // the newest registration's cameras
  EXPECT_EQ(n->registered_wall_ns, kWall0 + 10);
}

TEST(NodeRegistry, TheSameIdFromAnotherConnectionTakesOverAsARestartedNode) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("old", NodeId(4), Reg({7}), "", kT0, kWall0).accepted);
  // Its own camera is not "taken": the camera check skips the node itself. The old
  // connection has been silent since the process died (half offline_after at least).
  const int64_t later = kOfflineAfterNs / 2;
  const auto r = reg.Register("new", NodeId(4), Reg({7}), "", kT0 + later, kWall0 + later);
  EXPECT_TRUE(r.accepted) << r.reason;
  EXPECT_FALSE(r.came_online);
  EXPECT_EQ(reg.NodeOf("new"), NodeId(4));
  EXPECT_FALSE(reg.NodeOf("old").valid());  // the old connection is an unknown peer now
  ASSERT_EQ(reg.OnlineRoutes().size(), 1u);
  EXPECT_EQ(reg.OnlineRoutes()[0].routing_id, "new");
  EXPECT_EQ(reg.Snapshot().size(), 1u);
}

// Two nodes configured with one id: the second is refused while the first is heard (it
// once took the id over at each registration, 101 times in 10 s).
TEST(NodeRegistry, ASecondNodeWithTheSameIdIsRefusedWhileTheFirstIsHeard) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("first", NodeId(1), Reg({1}), "", kT0, kWall0).accepted);
  reg.Seen(NodeId(1), kT0 + 100'000'000, kWall0);
  const auto twin = reg.Register("twin", NodeId(1), Reg({1}), "", kT0 + 150'000'000, kWall0);
  EXPECT_FALSE(twin.accepted);
  EXPECT_NE(twin.reason.find("online on another connection"), std::string::npos) << twin.reason;
  EXPECT_EQ(reg.NodeOf("first"), NodeId(1));
  EXPECT_FALSE(reg.NodeOf("twin").valid());
}

// A node's CURVE key registers only its own id: node 3's key must not pose as node 1,
// bound in the config (node_keys) or, without it, by the first registration.
TEST(NodeRegistry, AKeyRegistersOnlyTheNodeItIsBoundTo) {
  NodeRegistry bound(kOfflineAfterNs, "");
  bound.SetKeyBindings({{1, "n1"}, {3, "n3"}});
  const auto posing = bound.Register("c3", NodeId(1), Reg({1}), "n3", kT0, kWall0);
  EXPECT_FALSE(posing.accepted);
  EXPECT_EQ(posing.reason, "key 'n3' belongs to node 3");
  EXPECT_FALSE(bound.Register("c9", NodeId(9), Reg({9}), "n9", kT0, kWall0).accepted);
  EXPECT_TRUE(bound.Register("c1", NodeId(1), Reg({1}), "n1", kT0, kWall0).accepted);
  EXPECT_TRUE(bound.Register("c3", NodeId(3), Reg({3}), "n3", kT0, kWall0).accepted);
  EXPECT_TRUE(bound.Snapshot().size() == 2u);
  // Refused again, node 1 keeps its own key in the status.
  EXPECT_FALSE(bound.Register("c3x", NodeId(1), Reg({1}), "n3", kT0, kWall0).accepted);
  ASSERT_NE(bound.Find(NodeId(1)), nullptr);
  EXPECT_EQ(bound.Find(NodeId(1))->user, "n1");

  NodeRegistry first_use(kOfflineAfterNs, "");
  ASSERT_TRUE(first_use.Register("c1", NodeId(1), Reg({1}), "n1", kT0, kWall0).accepted);
  ASSERT_TRUE(first_use.Register("c3", NodeId(3), Reg({3}), "n3", kT0, kWall0).accepted);
  const int64_t later = kT0 + 10 * kOfflineAfterNs;  // both long silent: not the twin check
  const auto as_one = first_use.Register("c3b", NodeId(1), Reg({1}), "n3", later, kWall0);
  EXPECT_FALSE(as_one.accepted);
  EXPECT_EQ(as_one.reason, "key 'n3' belongs to node 3");
  const auto other_key = first_use.Register("c1b", NodeId(1), Reg({1}), "n7", later, kWall0);
  EXPECT_FALSE(other_key.accepted);
  EXPECT_EQ(other_key.reason, "node 1 registers with another key");
  EXPECT_TRUE(first_use.Register("c1b", NodeId(1), Reg({1}), "n1", later, kWall0).accepted);
}

// The refusal of another rig names the node's hash, never the main's: that is what a
// peer would need to pass the check.
TEST(NodeRegistry, AnotherRigsRefusalDoesNotTellTheMainsHash) {
  NodeRegistry reg(kOfflineAfterNs, "secret-rig-hash");
  const auto r = reg.Register("c", NodeId(1), Reg({1}, "guess"), "", kT0, kWall0);
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(r.reason.find("guess"), std::string::npos) << r.reason;
  EXPECT_EQ(r.reason.find("secret-rig-hash"), std::string::npos) << r.reason;
}

TEST(NodeRegistry, SilenceLongerThanOfflineAfterMakesANodeOffline) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("a", NodeId(1), Reg({1, 2}), "", kT0, kWall0).accepted);
  ASSERT_TRUE(reg.Register("b", NodeId(2), Reg({3}), "", kT0, kWall0).accepted);
  reg.Seen(NodeId(2), kT0 + kOfflineAfterNs, kWall0 + kOfflineAfterNs);
  // Exactly offline_after of silence is still online.
  EXPECT_TRUE(reg.MarkSilentOffline(kT0 + kOfflineAfterNs, kWall0, 0).empty());
  const auto gone = reg.MarkSilentOffline(kT0 + kOfflineAfterNs + 1, kWall0 + 5, 42);
  ASSERT_EQ(gone.size(), 1u);
  EXPECT_EQ(gone[0].node_id, NodeId(1));
  EXPECT_EQ(gone[0].cameras, (std::vector<CameraId>{CameraId(1), CameraId(2)}));
  EXPECT_EQ(gone[0].silent_ns, kOfflineAfterNs + 1);
  EXPECT_FALSE(reg.NodeOf("a").valid());
  EXPECT_EQ(reg.OnlineCameras(), std::vector<CameraId>{CameraId(3)});
  const NodeState* n = reg.Find(NodeId(1));
  ASSERT_NE(n, nullptr);
  EXPECT_FALSE(n->online);
  ASSERT_EQ(n->offline_periods.size(), 1u);
  EXPECT_EQ(n->offline_periods[0].from_wall_ns, kWall0 + 5);
  EXPECT_EQ(n->offline_periods[0].to_wall_ns, 0);
  EXPECT_EQ(n->offline_periods[0].first_missed_sequence, 42);
  // Once offline it is not reported again; node 2 goes offline on its own silence.
  const auto later = reg.MarkSilentOffline(kT0 + 10 * kOfflineAfterNs, kWall0, 0);
  ASSERT_EQ(later.size(), 1u);
  EXPECT_EQ(later[0].node_id, NodeId(2));
}

TEST(NodeRegistry, OfflinePeriodsCountMissedSetsAndCloseOnRegistration) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("a", NodeId(1), Reg({1}), "", kT0, kWall0).accepted);
  ASSERT_TRUE(reg.Register("b", NodeId(2), Reg({2}), "", kT0, kWall0).accepted);
  reg.Seen(NodeId(2), kT0 + 2 * kOfflineAfterNs, kWall0);
  ASSERT_EQ(reg.MarkSilentOffline(kT0 + 2 * kOfflineAfterNs, kWall0 + 100, 10).size(), 1u);
  // Two sets without camera 1 (one absent, one listed missing), one that has it.
  CameraObservations cam1, cam2;
  cam1.camera_id = CameraId(1);
  cam2.camera_id = CameraId(2);
  AssembledSet without;
  without.frame_set.cameras.push_back(cam2);
  AssembledSet listed_missing = without;
  listed_missing.missing = {CameraId(1)};
  AssembledSet with = without;
  with.frame_set.cameras.push_back(cam1);
  reg.CountMissed(without);
  reg.CountMissed(listed_missing);
  reg.CountMissed(with);
  const auto r =
      reg.Register("a2", NodeId(1), Reg({1}), "", kT0 + 3 * kOfflineAfterNs, kWall0 + 200);
  EXPECT_TRUE(r.came_online);
  reg.CountMissed(without);  // online again: no longer counted
  const NodeState* n = reg.Find(NodeId(1));
  ASSERT_NE(n, nullptr);
  ASSERT_EQ(n->offline_periods.size(), 1u);
  EXPECT_EQ(n->offline_periods[0].frame_sets_missed, 2);
  EXPECT_EQ(n->offline_periods[0].from_wall_ns, kWall0 + 100);
  EXPECT_EQ(n->offline_periods[0].to_wall_ns, kWall0 + 200);
  EXPECT_EQ(reg.Find(NodeId(2))->offline_periods.size(), 0u);
}

TEST(NodeRegistry, KeepsTheNewestOfflinePeriods) {
  NodeRegistry reg(kOfflineAfterNs, "");
  int64_t t = kT0;
  for (int i = 0; i < static_cast<int>(kMaxOfflinePeriods) + 5; ++i) {
    ASSERT_TRUE(reg.Register("a", NodeId(1), Reg({1}), "", t, kWall0 + i).accepted);
    t += kOfflineAfterNs + 1;
    ASSERT_EQ(reg.MarkSilentOffline(t, kWall0 + i, i).size(), 1u);
  }
  const NodeState* n = reg.Find(NodeId(1));
  ASSERT_EQ(n->offline_periods.size(), kMaxOfflinePeriods);
  EXPECT_EQ(n->offline_periods.back().first_missed_sequence,
            static_cast<int64_t>(kMaxOfflinePeriods) + 4);
  EXPECT_EQ(n->offline_periods.front().first_missed_sequence, 5);
}

TEST(NodeRegistry, CountersAndTheReregisterThrottle) {
  NodeRegistry reg(kOfflineAfterNs, "");
  ASSERT_TRUE(reg.Register("a", NodeId(1), Reg({1}), "", kT0, kWall0).accepted);
  reg.Seen(NodeId(1), kT0 + 1, kWall0 + 1);
  reg.Seen(NodeId(1), kT0 + 2, kWall0 + 2);
  reg.CountObservations(NodeId(1));
  EXPECT_EQ(reg.CountRejected(NodeId(1)), 1u);
  EXPECT_EQ(reg.CountRejected(NodeId(1)), 2u);
  reg.CountSendDrop(NodeId(1));
  reg.CountSendDrop(NodeId(9));  // unknown: ignored
  const NodeState* n = reg.Find(NodeId(1));
  EXPECT_EQ(n->messages, 2u);
  EXPECT_EQ(n->observations, 1u);
  EXPECT_EQ(n->rejected, 2u);
  EXPECT_EQ(n->send_drops, 1u);
  EXPECT_EQ(n->last_seen_wall_ns, kWall0 + 2);
  EXPECT_EQ(reg.Snapshot().size(), 1u);

  EXPECT_TRUE(reg.ShouldAskToReregister("x", kT0));
  EXPECT_FALSE(reg.ShouldAskToReregister("x", kT0 + kReregisterIntervalNs));
  EXPECT_TRUE(reg.ShouldAskToReregister("y", kT0 + 1));  // per connection
  EXPECT_TRUE(reg.ShouldAskToReregister("x", kT0 + kReregisterIntervalNs + 1));
}

}  // namespace
}  // namespace ocelli
