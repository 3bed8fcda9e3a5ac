// Node and Main in one process over loopback TCP: the frame sets the main assembles are
// bit-identical to what the nodes' cameras produced; CURVE lets only allow-listed keys
// in; plaintext is refused off loopback; malformed frames are counted and the main
// keeps going; a node that stops is shown offline and the others keep flowing.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "ocelli/cluster/main_node.h"
#include "ocelli/cluster/node.h"
#include "ocelli/cluster/security.h"
#include "ocelli/proto/ocelli.pb.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

// Deterministic stand-in for capture + CameraStage: observations are a function of
// (camera, sequence), so the main's frame sets can be checked against them exactly.
CameraObservations Synthetic(CameraId camera, int64_t sequence) {
  CameraObservations o;
  o.camera_id = camera;
  o.sequence = sequence;
  o.timestamp_ns = 1'000'000 * sequence;
  o.exposure_us = 500;
  for (int i = 0; i < 3; ++i) {
    Observation2d d;
    d.uv_px = Eigen::Vector2d(100.0 / 3 + camera.value * 7.1 + sequence * 0.37 + i * 41.0 / 7,
                              200.0 / 7 + i * 1e-9 - sequence * 0.11);
    d.radius_px = 5 + i / 3.0;
    d.score = 0.9;
    d.track_id = Track2dId(i);
    o.observations.push_back(d);
  }
  return o;
}

class SyntheticCameras : public NodeCameras {
 public:
  explicit SyntheticCameras(std::vector<int64_t> ids) {
    for (int64_t id : ids) cameras_.push_back({CameraId(id), 640, 480});
  }
  std::vector<CameraInfo> cameras() const override { return cameras_; }
  int64_t num_frames() const override { return -1; }
  Output Process(int64_t sequence, double time_s, bool) override {
    Output out;
    for (const CameraInfo& c : cameras_)
      out.observations.push_back({Synthetic(c.camera_id, sequence), time_s});
    return out;
  }

 private:
  std::vector<CameraInfo> cameras_;
};

// SyntheticCameras that record what CONTROL asked of them, refusing one key.
class ControlledCameras : public SyntheticCameras {
 public:
  using SyntheticCameras::SyntheticCameras;
  std::vector<std::string> ApplyControl(const std::map<std::string, std::string>& parameters,
                                        const std::vector<CameraSettings>& settings) override {
    std::lock_guard<std::mutex> lock(mutex);
    std::vector<std::string> refused;
    for (const auto& [k, v] : parameters) {
      if (k == "bogus") {
        refused.push_back("parameter bogus: unknown");
      } else {
        applied[k] = v;
      }
    }
    for (const auto& c : settings) exposures.push_back(c.exposure_us);
    return refused;
  }
  std::mutex mutex;
  std::map<std::string, std::string> applied;
  std::vector<double> exposures;
};

struct Collected {
  std::mutex mutex;
  std::map<int64_t, AssembledSet> sets;
};

// Mains bind a port the system chooses (no race with other tests for a "free" port);
// nodes connect to the endpoint the started main reports.
MainOptions InsecureMain(int64_t frames) {
  MainOptions o;
  o.bind_endpoints = {"tcp://127.0.0.1:*"};
  o.insecure = true;
  o.rate_hz = 200;
  o.num_frames = frames;
  o.assembler.deadline_ns = 200'000'000;
  return o;
}

std::string EndpointOf(const Main& main) { return main.status().endpoints.at(0); }

NodeOptions InsecureNode(const std::string& endpoint, int64_t id) {
  NodeOptions o;
  o.node_id = NodeId(id);
  o.main_endpoint = endpoint;
  o.insecure = true;
  return o;
}

bool WaitFor(const std::function<bool()>& cond, double seconds) {
  const int64_t until = MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
  while (MonotonicNs() < until) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return cond();
}

TEST(Cluster, TwoNodesDeliverBitIdenticalFrameSets) {
  Collected got;
  MainOptions mo = InsecureMain(60);
  mo.wait_for_cameras = {CameraId(0), CameraId(1), CameraId(2), CameraId(3)};
  Main main(
      mo, [](const FrameSet&) { return TrackedSet{}; },
      [&](const AssembledSet& s, const TrackedSet&) {
        std::lock_guard<std::mutex> lock(got.mutex);
        got.sets[s.frame_set.sequence] = s;
      });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  Node a(InsecureNode(ep, 1), std::make_unique<SyntheticCameras>(std::vector<int64_t>{0, 1}));
  Node b(InsecureNode(ep, 2), std::make_unique<SyntheticCameras>(std::vector<int64_t>{2, 3}));
  ASSERT_TRUE(a.Start().ok());
  ASSERT_TRUE(b.Start().ok());
  ASSERT_TRUE(main.WaitFinished(20)) << ToJson(main.status()).dump(2);
  std::lock_guard<std::mutex> lock(got.mutex);
  ASSERT_EQ(got.sets.size(), 60u);
  for (const auto& [seq, set] : got.sets) {
    ASSERT_TRUE(set.complete) << "sequence " << seq;
    ASSERT_EQ(set.frame_set.cameras.size(), 4u);
    EXPECT_DOUBLE_EQ(set.frame_set.time_s, seq / 30.0);
    for (int c = 0; c < 4; ++c) {
      const CameraObservations want = Synthetic(CameraId(c), seq);
      const CameraObservations& have = set.frame_set.cameras[c];
      EXPECT_EQ(have.camera_id, want.camera_id);
      ASSERT_EQ(have.observations.size(), want.observations.size());
      for (size_t i = 0; i < want.observations.size(); ++i) {
        EXPECT_EQ(have.observations[i].uv_px, want.observations[i].uv_px);  // bit for bit
        EXPECT_EQ(have.observations[i].radius_px, want.observations[i].radius_px);
        EXPECT_EQ(have.observations[i].track_id, want.observations[i].track_id);
      }
    }
  }
  const MainStatus st = main.status();
  EXPECT_EQ(st.rejected, 0u);
  EXPECT_EQ(st.process_drops, 0u);
  EXPECT_EQ(st.assembler.complete, 60u);
  EXPECT_GE(a.counters().sent, 120u);
}

// The main's CONTROL (parameters, camera settings) reaches the node's cameras, applied
// on the node's worker between frames; what the cameras refuse is in the node's
// counters.
TEST(Cluster, ControlReachesTheNodesCameras) {
  MainOptions mo = InsecureMain(400);
  mo.rate_hz = 100;
  mo.wait_for_cameras = {CameraId(0)};
  Main main(
      mo, [](const FrameSet&) { return TrackedSet{}; },
      [](const AssembledSet&, const TrackedSet&) {});
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  auto cams = std::make_unique<ControlledCameras>(std::vector<int64_t>{0});
  ControlledCameras* seen = cams.get();
  Node node(InsecureNode(ep, 1), std::move(cams));
  ASSERT_TRUE(node.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return node.counters().frames > 5; }, 10));
  ControlMsg c;
  c.parameters = {{"camera_stage.min_radius_px", "4"}, {"bogus", "1"}};
  CameraSettings s;
  s.camera_id = CameraId(0);
  s.exposure_us = 1500;
  c.camera_settings = {s};
  main.SendControl(NodeId(1), c);
  ASSERT_TRUE(WaitFor([&] { return node.counters().controls_applied == 1; }, 10));
  {
    std::lock_guard<std::mutex> lock(seen->mutex);
    EXPECT_EQ(seen->applied.at("camera_stage.min_radius_px"), "4");
    EXPECT_EQ(seen->applied.count("bogus"), 0u);
    ASSERT_EQ(seen->exposures.size(), 1u);
    EXPECT_EQ(seen->exposures[0], 1500);
  }
  EXPECT_EQ(node.counters().last_control_refusal, "parameter bogus: unknown");
  // ... and the main hears it in the node's next status.
  EXPECT_TRUE(WaitFor(
      [&] {
        const nlohmann::json j = ToJson(main.status());
        for (const auto& n : j["nodes"]) {
          if (n["reported"]["control_refusal"] == "parameter bogus: unknown") return true;
        }
        return false;
      },
      10))
      << ToJson(main.status()).dump(2);
  node.Stop();
  main.Stop();
}

// SyntheticCameras that also give images whose pixels say which camera and frame they
// are: grey (sequence mod 251) everywhere, the camera id in the top-left pixel.
class ImagingCameras : public SyntheticCameras {
 public:
  explicit ImagingCameras(std::vector<int64_t> ids) : SyntheticCameras(ids) {}
  Output Process(int64_t sequence, double time_s, bool want_images) override {
    Output out = SyntheticCameras::Process(sequence, time_s, want_images);
    if (!want_images) return out;
    for (const CameraInfo& c : cameras()) {
      cv::Mat im(c.height, c.width, CV_8U, cv::Scalar(static_cast<int>(sequence % 251)));
      im.at<uint8_t>(0, 0) = static_cast<uint8_t>(c.camera_id.value);
      out.images.emplace_back(c.camera_id, im);
    }
    return out;
  }
};

// A grab (board views for calibration) brings one full-resolution, lossless image of
// every camera, all of the same frame, the first triggered after the request; a node
// whose cameras give no images says so in its control refusal.
TEST(Cluster, GrabBringsEveryCamerasFullImageOfOneFrame) {
  MainOptions mo = InsecureMain(0);
  mo.rate_hz = 100;
  mo.wait_for_cameras = {CameraId(0), CameraId(1), CameraId(2), CameraId(3)};
  Main main(
      mo, [](const FrameSet&) { return TrackedSet{}; },
      [](const AssembledSet&, const TrackedSet&) {});
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  NodeOptions with_thumbnails = InsecureNode(ep, 1);
  with_thumbnails.thumbnail_interval_ms = 20;  // thumbnails go on beside the grab
  Node n1(with_thumbnails, std::make_unique<ImagingCameras>(std::vector<int64_t>{0, 2}));
  Node n2(InsecureNode(ep, 2), std::make_unique<ImagingCameras>(std::vector<int64_t>{1}));
  Node n3(InsecureNode(ep, 3), std::make_unique<SyntheticCameras>(std::vector<int64_t>{3}));
  for (Node* n : {&n1, &n2, &n3}) ASSERT_TRUE(n->Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed > 20; }, 10));
  for (int round = 0; round < 3; ++round) {
    const int64_t from = main.RequestGrab();
    ASSERT_TRUE(WaitFor(
        [&] {
          for (int64_t c : {0, 1, 2}) {
            std::optional<ThumbnailMsg> g = main.grab(CameraId(c));
            if (!g || g->sequence < from) return false;
          }
          return true;
        },
        10))
        << "round " << round;
    const int64_t seq = main.grab(CameraId(0))->sequence;
    EXPECT_EQ(seq, from) << "the first frame triggered after the request";
    for (int64_t c : {0, 1, 2}) {
      const ThumbnailMsg g = *main.grab(CameraId(c));
      EXPECT_EQ(g.sequence, seq) << "camera " << c;
      EXPECT_TRUE(g.full_resolution);
      EXPECT_EQ(g.format, ThumbnailMsg::Format::kPng);
      const cv::Mat im =
          cv::imdecode(std::vector<uchar>(g.data.begin(), g.data.end()), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(im.cols, 640);
      ASSERT_EQ(im.rows, 480);
      EXPECT_EQ(im.at<uint8_t>(0, 0), c);
      EXPECT_EQ(im.at<uint8_t>(479, 639), seq % 251) << "camera " << c;
    }
    // The regular thumbnail stays what it was: scaled down.
    std::optional<ThumbnailMsg> t = main.thumbnail(CameraId(0));
    ASSERT_TRUE(t);
    EXPECT_FALSE(t->full_resolution);
    EXPECT_LE(std::max(t->width, t->height), 320);
  }
  EXPECT_FALSE(main.grab(CameraId(3)));
  EXPECT_NE(n3.counters().last_control_refusal.find("camera 3 has no image"), std::string::npos)
      << n3.counters().last_control_refusal;
  for (Node* n : {&n1, &n2, &n3}) n->Stop();
  main.Stop();
}

// Free-running: no per-frame trigger; the main's START gives every node the same start
// time and period, each node times frame k on its own clock, the main assembles by k.
// Truth: a node's frame k is Synthetic(camera, k), so a node a frame off from another
// would put mismatching observations in one set.
TEST(Cluster, FreeRunningNodesAgreeOnTheFrameIndex) {
  Collected got;
  MainOptions mo = InsecureMain(0);
  mo.trigger_mode = TriggerMode::kFreeRunning;
  mo.rate_hz = 100;
  mo.wait_for_cameras = {CameraId(0), CameraId(1), CameraId(2)};
  Main main(
      mo, [](const FrameSet&) { return TrackedSet{}; },
      [&](const AssembledSet& s, const TrackedSet&) {
        std::lock_guard<std::mutex> lock(got.mutex);
        got.sets[s.frame_set.sequence] = s;
      });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  Node a(InsecureNode(ep, 1), std::make_unique<SyntheticCameras>(std::vector<int64_t>{0, 1}));
  Node b(InsecureNode(ep, 2), std::make_unique<SyntheticCameras>(std::vector<int64_t>{2}));
  ASSERT_TRUE(a.Start().ok());
  ASSERT_TRUE(b.Start().ok());
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard<std::mutex> lock(got.mutex);
        return got.sets.size() >= 100;
      },
      20))
      << ToJson(main.status()).dump(2);
  a.Stop();
  b.Stop();
  const MainStatus final_status = main.status();
  const std::string main_status = ToJson(final_status).dump(2);
  main.Stop();
  std::lock_guard<std::mutex> lock(got.mutex);
  int complete = 0;
  int64_t first = got.sets.begin()->first, last = got.sets.rbegin()->first;
  for (const auto& [seq, set] : got.sets) {
    complete += set.complete ? 1 : 0;
    for (const CameraObservations& have : set.frame_set.cameras) {
      const CameraObservations want = Synthetic(have.camera_id, seq);
      ASSERT_EQ(have.observations.size(), want.observations.size());
      for (size_t i = 0; i < want.observations.size(); ++i) {
        EXPECT_EQ(have.observations[i].uv_px, want.observations[i].uv_px) << "set " << seq;
      }
    }
  }
  // Real time: a late node skips frames, a starved main drops the oldest waiting set, and
  // both count them. Every missing index was skipped by both nodes or dropped by the main,
  // every incomplete set skipped by one node; nothing else is lost (a set at the very end
  // may be cut short).
  const uint64_t skipped_a = a.counters().free_running_skipped;
  const uint64_t skipped_b = b.counters().free_running_skipped;
  const int64_t missing = last - first + 1 - static_cast<int64_t>(got.sets.size());
  auto counters = [](const Node& n) {
    const NodeCounters c = n.counters();
    return "frames " + std::to_string(c.frames) + " sent " + std::to_string(c.sent) +
           " send drops " + std::to_string(c.send_drops) + " unregistered drops " +
           std::to_string(c.unregistered_drops) + " skipped " +
           std::to_string(c.free_running_skipped);
  };
  std::string seqs;
  for (const auto& [seq, set] : got.sets) seqs += std::to_string(seq) + (set.complete ? " " : "i ");
  EXPECT_LE(missing,
            static_cast<int64_t>(std::min(skipped_a, skipped_b) + final_status.process_drops))
      << "node a: " << counters(a) << "\nnode b: " << counters(b) << "\nsets: " << seqs
      << "\nmain: " << main_status;
  EXPECT_LE(static_cast<int64_t>(got.sets.size()) - complete,
            static_cast<int64_t>(skipped_a + skipped_b) + 2);
  std::cout << "free-running: " << got.sets.size() << " sets, " << missing << " missing, "
            << skipped_a << " + " << skipped_b << " frames skipped by late nodes\n";
}

TEST(Cluster, PlaintextOffLoopbackIsRefused) {
  MainOptions mo = InsecureMain(1);
  mo.bind_endpoints = {"tcp://0.0.0.0:7999"};
  Main main(mo, [](const FrameSet&) { return TrackedSet{}; });
  Status s = main.Start();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("refusing plaintext"), std::string::npos) << s.message();
  NodeOptions no = InsecureNode("tcp://10.1.2.3:7999", 1);
  Node node(no, std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  s = node.Start();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("10.1.2.3"), std::string::npos) << s.message();
}

class KeyDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("ocelli_keys_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  CurveKeyPair Make(const std::string& sub, const std::string& name) {
    Result<CurveKeyPair> k = GenerateCurveKeyPair();
    EXPECT_TRUE(k.ok());
    EXPECT_TRUE(WriteKeyPair((dir_ / sub).string(), name, *k).ok());
    return *k;
  }
  std::filesystem::path dir_;
};

TEST_F(KeyDir, KeyFilesRoundTripWithPrivateMode) {
  const CurveKeyPair k = Make("a", "node1");
  struct stat st {};
  ASSERT_EQ(::stat((dir_ / "a/node1.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  Result<CurveKeyPair> back = ReadKeyPair((dir_ / "a/node1.key").string());
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->public_z85, k.public_z85);
  EXPECT_EQ(back->secret_z85, k.secret_z85);
  EXPECT_EQ(*ReadPublicKey((dir_ / "a/node1.pub").string()), k.public_z85);
  EXPECT_FALSE(WriteKeyPair((dir_ / "a").string(), "node1", k).ok());  // never overwrites
  Result<std::vector<AllowedKey>> allow = ReadAllowList((dir_ / "a").string());
  ASSERT_TRUE(allow.ok());
  ASSERT_EQ(allow->size(), 1u);
  EXPECT_EQ((*allow)[0].name, "node1");
  EXPECT_FALSE(ReadKeyPair((dir_ / "a/node1.pub").string()).ok());
}

TEST_F(KeyDir, CurveAdmitsAllowListedNodesOnlyAndWrongKeysGetNothingThrough) {
  const CurveKeyPair main_keys = Make("main", "main");
  Make("allowed", "node1");
  const CurveKeyPair node1 = *ReadKeyPair((dir_ / "allowed/node1.key").string());
  const CurveKeyPair intruder = Make("other", "intruder");
  MainOptions mo = InsecureMain(0);
  mo.insecure = false;
  mo.keys = main_keys;
  mo.allowed_nodes = *ReadAllowList((dir_ / "allowed").string());
  Main main(mo, [](const FrameSet&) { return TrackedSet{}; });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  auto node_options = [&](int64_t id, const CurveKeyPair& keys) {
    NodeOptions o = InsecureNode(ep, id);
    o.insecure = false;
    o.keys = keys;
    o.main_public_key = main_keys.public_z85;
    return o;
  };
  Node bad(node_options(2, intruder), std::make_unique<SyntheticCameras>(std::vector<int64_t>{1}));
  ASSERT_TRUE(bad.Start().ok());
  Node good(node_options(1, node1), std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  ASSERT_TRUE(good.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= 20; }, 10));
  ASSERT_TRUE(WaitFor([&] { return main.status().refused_keys >= 1; }, 5));
  const MainStatus st = main.status();
  ASSERT_EQ(st.nodes.size(), 1u) << ToJson(st).dump(2);  // the intruder never registered
  EXPECT_EQ(st.nodes[0].node_id, NodeId(1));
  EXPECT_EQ(st.nodes[0].user, "node1");
  EXPECT_EQ(st.rejected_unknown_peer, 0u);
  EXPECT_EQ(st.rejected, 0u);
  EXPECT_FALSE(bad.counters().registered);
  EXPECT_EQ(bad.counters().sent, 0u);
  EXPECT_NE(st.recent_refusals.at(0).find(intruder.public_z85), std::string::npos);
  // A client that does not even know the main's key (plaintext) gets nowhere either.
  // It has had its chances once it has tried to register several times.
  NodeOptions plain = InsecureNode(ep, 3);
  Node plain_node(plain, std::make_unique<SyntheticCameras>(std::vector<int64_t>{2}));
  ASSERT_TRUE(plain_node.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return plain_node.counters().register_attempts >= 5; }, 10));
  EXPECT_EQ(main.status().nodes.size(), 1u);
  EXPECT_FALSE(plain_node.counters().registered);
}

TEST(Cluster, MalformedMessagesAreCountedAndTheMainKeepsRunning) {
  MainOptions mo = InsecureMain(0);
  mo.offline_after_ms = 30000;  // the hostile peer sends no heartbeats; keep it registered
  Main main(mo, [](const FrameSet&) { return TrackedSet{}; });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  Node good(InsecureNode(ep, 1), std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  ASSERT_TRUE(good.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= 5; }, 10));

  // A hostile peer: registers properly as node 7, then sends junk of every kind.
  zmq::context_t ctx;
  zmq::socket_t evil(ctx, zmq::socket_type::dealer);
  evil.set(zmq::sockopt::linger, 0);
  evil.connect(ep);
  auto send = [&](const std::string& bytes) {
    evil.send(zmq::buffer(bytes), zmq::send_flags::none);
  };
  send(Encode(Message{NodeId(7), 1, 0, RegisterMsg{{{CameraId(5), 640, 480}}, "evil", ""}}));
  ASSERT_TRUE(WaitFor([&] { return main.status().nodes.size() == 2; }, 5));
  std::vector<std::string> junk;
  junk.push_back("garbage that is not protobuf at all \xff\xfe");
  const std::string obs =
      Encode(Message{NodeId(7), 2, 0, ObservationsMsg{Synthetic(CameraId(5), 3), 0.1}});
  junk.push_back(obs.substr(0, obs.size() / 2));  // truncated
  wire::Envelope e;
  e.ParseFromString(obs);
  e.set_protocol_version(99);
  junk.push_back(e.SerializeAsString());  // wrong version
  e.set_protocol_version(kProtocolVersion);
  e.mutable_observations()->mutable_detections(0)->set_u_px(std::nan(""));
  junk.push_back(e.SerializeAsString());  // NaN
  e.mutable_observations()->mutable_detections(0)->set_u_px(1);
  for (int i = 0; i < 10001; ++i) e.mutable_observations()->add_detections();
  junk.push_back(e.SerializeAsString());       // absurd count
  junk.push_back(std::string(5u << 20, 'x'));  // > 4 MiB
  junk.push_back(Encode(Message{
      NodeId(7), 3, 0, ObservationsMsg{Synthetic(CameraId(0), 3), 0.1}}));  // not its camera
  junk.push_back(Encode(Message{NodeId(1), 4, 0, HeartbeatMsg{1}}));        // impersonating node 1
  junk.push_back(
      Encode(Message{NodeId(7), 5, 0, TriggerMsg{1, 0, 0, true}}));  // nodes don't trigger
  for (const std::string& j : junk) send(j);
  ASSERT_TRUE(WaitFor([&] { return main.status().rejected >= junk.size(); }, 5))
      << ToJson(main.status()).dump(2);
  const uint64_t before = main.status().frame_sets_processed;
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= before + 10; }, 5));
  const MainStatus st = main.status();
  EXPECT_EQ(st.rejected, junk.size());
  for (const NodeState& n : st.nodes) {
    if (n.node_id == NodeId(7)) {
      EXPECT_EQ(n.rejected, junk.size());
    }
    if (n.node_id == NodeId(1)) {
      EXPECT_EQ(n.rejected, 0u);
    }
  }
  EXPECT_NE(st.last_reject.find("node 7"), std::string::npos) << st.last_reject;
  EXPECT_EQ(st.refused_registrations, 0u);

  // Registrations the main refuses are counted apart (node id 0; node 1's camera).
  send(Encode(Message{NodeId(0), 6, 0, RegisterMsg{{{CameraId(6), 640, 480}}, "evil", ""}}));
  send(Encode(Message{NodeId(8), 7, 0, RegisterMsg{{{CameraId(0), 640, 480}}, "evil", ""}}));
  ASSERT_TRUE(WaitFor([&] { return main.status().refused_registrations >= 2; }, 5))
      << ToJson(main.status()).dump(2);
  EXPECT_EQ(main.status().refused_registrations, 2u);
  EXPECT_EQ(ToJson(main.status())["refused_registrations"], 2);
  EXPECT_EQ(main.status().nodes.size(), 2u);
}

TEST(Cluster, StoppedNodeGoesOfflineOthersContinueAndItComesBack) {
  std::mutex mutex;
  std::map<int64_t, size_t> cameras_in_set;
  MainOptions mo = InsecureMain(0);
  mo.rate_hz = 100;
  mo.assembler.deadline_ns = 50'000'000;
  mo.wait_for_cameras = {CameraId(0), CameraId(1)};
  Main main(
      mo, [](const FrameSet&) { return TrackedSet{}; },
      [&](const AssembledSet& s, const TrackedSet&) {
        std::lock_guard<std::mutex> lock(mutex);
        cameras_in_set[s.frame_set.sequence] = s.frame_set.cameras.size();
      });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = EndpointOf(main);
  Node a(InsecureNode(ep, 1), std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  auto b = std::make_unique<Node>(InsecureNode(ep, 2),
                                  std::make_unique<SyntheticCameras>(std::vector<int64_t>{1}));
  ASSERT_TRUE(a.Start().ok());
  ASSERT_TRUE(b->Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= 20; }, 10));
  b.reset();  // node 2 gone
  const int64_t stopped = MonotonicNs();
  auto node2 = [&]() {
    for (const NodeState& n : main.status().nodes)
      if (n.node_id == NodeId(2)) return n;
    return NodeState();
  };
  ASSERT_TRUE(WaitFor([&] { return !node2().online; }, 3));
  // Offline after offline_after_ms of silence, seen at the next heartbeat tick; twice
  // that as the margin for a loaded machine.
  const double offline_after_s = (MonotonicNs() - stopped) * 1e-9;
  EXPECT_LT(offline_after_s, 2 * (mo.offline_after_ms + mo.heartbeat_ms) * 1e-3);
  const uint64_t at_offline = main.status().frame_sets_processed;
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= at_offline + 20; }, 3));
  b = std::make_unique<Node>(InsecureNode(ep, 2),
                             std::make_unique<SyntheticCameras>(std::vector<int64_t>{1}));
  const int64_t restarted = MonotonicNs();
  ASSERT_TRUE(b->Start().ok());
  ASSERT_TRUE(WaitFor([&] { return node2().online; }, 2.0));
  // Used again: a complete frame set after the restart, within 2 s.
  const int64_t seq_now = main.status().next_sequence;
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        for (auto it = cameras_in_set.lower_bound(seq_now); it != cameras_in_set.end(); ++it) {
          if (it->second == 2) return true;
        }
        return false;
      },
      2.0));
  EXPECT_LT((MonotonicNs() - restarted) * 1e-9, 2.0);
  const NodeState n2 = node2();
  ASSERT_EQ(n2.offline_periods.size(), 1u);
  EXPECT_GT(n2.offline_periods[0].to_wall_ns, n2.offline_periods[0].from_wall_ns);
  EXPECT_GE(n2.offline_periods[0].frame_sets_missed, 20);
  EXPECT_EQ(n2.registrations, 2u);
  // Tracking never stopped: every sequence up to now was processed, in order.
  std::lock_guard<std::mutex> lock(mutex);
  int64_t expect = cameras_in_set.begin()->first;
  for (const auto& [seq, n] : cameras_in_set) EXPECT_EQ(seq, expect++);
}

TEST(Cluster, NodesReconnectWhenTheMainRestarts) {
  std::string endpoint = "tcp://127.0.0.1:*";
  auto make_main = [&] {
    MainOptions o = InsecureMain(0);
    o.bind_endpoints = {endpoint};  // the restarted main takes the first one's port
    auto m = std::make_unique<Main>(o, [](const FrameSet&) { return TrackedSet{}; });
    EXPECT_TRUE(m->Start().ok());
    return m;
  };
  auto main = make_main();
  endpoint = EndpointOf(*main);
  NodeOptions no = InsecureNode(endpoint, 1);
  no.exit_when_main_ends = false;  // wait for the next main
  Node a(no, std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  ASSERT_TRUE(a.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main->status().frame_sets_processed >= 10; }, 10));
  main.reset();
  // The node notices within its main_timeout_ms (plus a heartbeat and load margin) and
  // starts registering again.
  const double notice_s = (no.main_timeout_ms + no.heartbeat_ms) * 1e-3;
  ASSERT_TRUE(WaitFor([&] { return !a.counters().registered; }, 3 * notice_s + 2));
  main = make_main();
  const int64_t t0 = MonotonicNs();
  ASSERT_TRUE(WaitFor([&] { return main->status().frame_sets_processed >= 10; }, 10))
      << ToJson(main->status()).dump(2);
  // Back within a few register retries and ten frame sets at the trigger rate, with the
  // margin a loaded 2-core machine needs.
  const double bound_s =
      3 * (kWaitingForMainRegisterMs * 1e-3 + 10.0 / InsecureMain(0).rate_hz) + 1.0;
  EXPECT_LT((MonotonicNs() - t0) * 1e-9, bound_s);
  EXPECT_EQ(a.counters().registrations, 2u);
  EXPECT_FALSE(a.main_ended());
}

// A main that ends its run says so: a node set to exit (the default) learns it at once
// and stops registering, instead of calling a main that is gone for good.
TEST(Cluster, NodesLearnThatTheMainEndedAndStopRegistering) {
  Main main(InsecureMain(0), [](const FrameSet&) { return TrackedSet{}; });
  ASSERT_TRUE(main.Start().ok());
  Node a(InsecureNode(EndpointOf(main), 1),
         std::make_unique<SyntheticCameras>(std::vector<int64_t>{0}));
  ASSERT_TRUE(a.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= 10; }, 10));
  EXPECT_FALSE(a.main_ended());
  main.Stop();
  // SHUTDOWN travels on the open connection: well within the node's main timeout.
  ASSERT_TRUE(WaitFor([&] { return a.main_ended(); }, 1e-3 * InsecureNode("", 1).main_timeout_ms));
  EXPECT_FALSE(a.counters().registered);
  const uint64_t attempts = a.counters().register_attempts;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(a.counters().register_attempts, attempts);
  a.Stop();
}

}  // namespace
}  // namespace ocelli
