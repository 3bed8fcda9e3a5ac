#include "ocelli/stream/live_stream.h"

#include <google/protobuf/stubs/logging.h>
#include <gtest/gtest.h>
#include <lo/lo.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>
#include <zmq.hpp>

#include "ocelli/proto/stream.pb.h"
#include "ocelli/stream/stream_encoding.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

// A frame set with `n` markers and one body, every field set to a value of its own.
StreamFrameData MakeFrame(int64_t frame, int n) {
  StreamFrameData f;
  f.frame = frame;
  f.time_s = frame / 30.0;
  f.exposure_ns = 1'000'000'000 + frame;
  f.cameras = 4;
  f.cameras_missing = 1;
  for (int i = 0; i < n; ++i) {
    Marker3d m;
    m.id = MarkerId(i + 1);
    m.p_in_world = {frame + 0.125 * i, -2.5 * i, 300.0 + i};
    m.filtered_p_in_world = m.p_in_world + Eigen::Vector3d(0.01, 0.02, 0.03);
    m.velocity_mm_per_s = {10.0 * i, 0, -1};
    m.covariance = Eigen::Matrix3d::Identity() * 0.0004;
    m.n_cameras = 3;
    m.residual_px = 0.05 * i;
    m.predicted = i == 1;
    f.tracked.markers.push_back(m);
  }
  BodyPose b;
  b.name = "drone1";
  b.world_from_body_rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  b.world_from_body_translation = {1, 2, 3.0 + frame};
  b.rmse_mm = 0.02;
  b.n_markers = 4;
  b.marker_ids = {MarkerId(1), MarkerId(-1), MarkerId(3), MarkerId(4)};
  b.covariance(0, 0) = 1e-6;
  f.tracked.bodies.push_back(b);
  return f;
}

bool WaitFor(const std::function<bool()>& ok, double seconds) {
  const int64_t end = MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
  while (MonotonicNs() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return ok();
}

zmq::socket_t Subscriber(zmq::context_t& ctx, const std::string& endpoint) {
  zmq::socket_t s(ctx, zmq::socket_type::sub);
  s.set(zmq::sockopt::subscribe, "");
  s.set(zmq::sockopt::rcvtimeo, 5000);
  s.connect(endpoint);
  return s;
}

TEST(LiveStream, EveryFieldArrivesAsPublishedInProtobufAndJson) {
  LiveStreamOptions o;
  o.protobuf_endpoint = "tcp://127.0.0.1:*";
  o.json_endpoint = "tcp://127.0.0.1:0";
  o.insecure = true;
  auto stream = LiveStream::Start(o);
  ASSERT_TRUE(stream.ok()) << stream.status().message();
  const std::vector<std::string> eps = (*stream)->endpoints();
  ASSERT_EQ(eps.size(), 2u);
  EXPECT_EQ(eps[0].rfind("tcp://127.0.0.1:", 0), 0u);
  EXPECT_NE(eps[0], eps[1]);
  zmq::context_t ctx(1);
  zmq::socket_t pb = Subscriber(ctx, eps[0]);
  zmq::socket_t js = Subscriber(ctx, eps[1]);
  ASSERT_TRUE(WaitFor([&] { return (*stream)->stats().subscribers == 2; }, 10));
  // The subscription itself travels after the handshake: give it a moment.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  constexpr int kFrames = 40;
  for (int k = 0; k < kFrames; ++k) (*stream)->Publish(MakeFrame(k, 3));
  for (int k = 0; k < kFrames; ++k) {
    const StreamFrameData want = MakeFrame(k, 3);
    zmq::message_t msg;
    ASSERT_TRUE(pb.recv(msg)) << "protobuf frame " << k;
    stream::StreamFrame got;
    ASSERT_TRUE(got.ParseFromArray(msg.data(), static_cast<int>(msg.size())));
    EXPECT_EQ(got.version(), 1u);
    EXPECT_EQ(got.frame(), k);
    EXPECT_EQ(got.time_s(), want.time_s);
    EXPECT_EQ(got.exposure_ns(), want.exposure_ns);
    EXPECT_EQ(got.cameras(), 4);
    EXPECT_EQ(got.cameras_missing(), 1);
    EXPECT_GT(got.sent_monotonic_ns(), 0);
    EXPECT_LE(got.sent_monotonic_ns(), MonotonicNs());
    ASSERT_EQ(got.markers_size(), 3);
    for (int i = 0; i < 3; ++i) {
      const Marker3d& m = want.tracked.markers[i];
      const stream::StreamMarker& g = got.markers(i);
      EXPECT_EQ(g.id(), m.id.value);
      EXPECT_EQ(g.position_mm().x(), m.p_in_world.x());
      EXPECT_EQ(g.position_mm().y(), m.p_in_world.y());
      EXPECT_EQ(g.position_mm().z(), m.p_in_world.z());
      EXPECT_EQ(g.filtered_position_mm().z(), m.filtered_p_in_world.z());
      EXPECT_EQ(g.velocity_mm_per_s().x(), m.velocity_mm_per_s.x());
      EXPECT_NEAR(g.position_sd_mm(), 0.02, 1e-12);
      EXPECT_EQ(g.n_cameras(), 3);
      EXPECT_EQ(g.residual_px(), m.residual_px);
      EXPECT_EQ(g.predicted(), i == 1);
    }
    ASSERT_EQ(got.bodies_size(), 1);
    const stream::StreamBody& b = got.bodies(0);
    EXPECT_EQ(b.name(), "drone1");
    EXPECT_EQ(b.position_mm().z(), 3.0 + k);
    EXPECT_NEAR(b.orientation().w(), std::cos(0.15), 1e-15);
    EXPECT_NEAR(b.orientation().z(), std::sin(0.15), 1e-15);
    EXPECT_EQ(b.n_markers(), 4);
    ASSERT_EQ(b.marker_ids_size(), 4);
    EXPECT_EQ(b.marker_ids(1), -1);
    ASSERT_EQ(b.covariance_size(), 36);
    EXPECT_EQ(b.covariance(0), 1e-6);

    ASSERT_TRUE(js.recv(msg)) << "json frame " << k;
    const nlohmann::json j = nlohmann::json::parse(msg.to_string());
    EXPECT_EQ(j["frame"], k);
    ASSERT_EQ(j["markers"].size(), 3u);
    // Doubles survive the JSON text exactly (shortest round-trip form).
    EXPECT_EQ(j["markers"][2]["position_mm"][0].get<double>(),
              want.tracked.markers[2].p_in_world.x());
    EXPECT_EQ(j["markers"][1]["predicted"], true);
    EXPECT_EQ(j["bodies"][0]["name"], "drone1");
    EXPECT_EQ(j["bodies"][0]["orientation_wxyz"].size(), 4u);
  }
  EXPECT_TRUE(WaitFor([&] { return (*stream)->stats().published == kFrames; }, 5));
  EXPECT_EQ((*stream)->stats().dropped, 0u);
}

TEST(LiveStream, PlaintextOffLoopbackAndBadTargetsAreRefused) {
  LiveStreamOptions o;
  o.insecure = true;
  o.protobuf_endpoint = "tcp://0.0.0.0:7201";
  EXPECT_FALSE(LiveStream::Start(o).ok());
  o.protobuf_endpoint = "tcp://127.0.0.1:*";
  o.osc_target = "localhost";
  auto r = LiveStream::Start(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("HOST:PORT"), std::string::npos) << r.status().message();
  o.osc_target = "";
  o.insecure = false;  // CURVE without keys
  EXPECT_FALSE(LiveStream::Start(o).ok());
}

TEST(LiveStream, AnEndpointInUseIsAnErrorNamingIt) {
  LiveStreamOptions o;
  o.insecure = true;
  o.protobuf_endpoint = "tcp://127.0.0.1:*";
  auto first = LiveStream::Start(o);
  ASSERT_TRUE(first.ok());
  o.protobuf_endpoint = (*first)->endpoints()[0];
  auto second = LiveStream::Start(o);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find(o.protobuf_endpoint), std::string::npos);
}

TEST(LiveStream, CurveLetsAllowedSubscribersInAndRefusesOthers) {
  auto server = GenerateCurveKeyPair();
  auto client = GenerateCurveKeyPair();
  auto stranger = GenerateCurveKeyPair();
  ASSERT_TRUE(server.ok() && client.ok() && stranger.ok());
  LiveStreamOptions o;
  o.protobuf_endpoint = "tcp://127.0.0.1:*";
  o.keys = *server;
  o.allowed_subscribers = {{"viewer", client->public_z85}};
  auto stream = LiveStream::Start(o);
  ASSERT_TRUE(stream.ok()) << stream.status().message();
  const std::string ep = (*stream)->endpoints()[0];
  zmq::context_t ctx(1);
  zmq::socket_t good(ctx, zmq::socket_type::sub);
  MakeCurveClient(good, *client, server->public_z85);
  good.set(zmq::sockopt::subscribe, "");
  good.set(zmq::sockopt::rcvtimeo, 5000);
  good.connect(ep);
  zmq::socket_t bad(ctx, zmq::socket_type::sub);
  MakeCurveClient(bad, *stranger, server->public_z85);
  bad.set(zmq::sockopt::subscribe, "");
  bad.set(zmq::sockopt::rcvtimeo, 300);
  bad.connect(ep);
  ASSERT_TRUE(WaitFor([&] { return (*stream)->stats().refused >= 1; }, 10));
  ASSERT_TRUE(WaitFor([&] { return (*stream)->stats().subscribers == 1; }, 10));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  (*stream)->Publish(MakeFrame(7, 2));
  zmq::message_t msg;
  ASSERT_TRUE(good.recv(msg));
  stream::StreamFrame got;
  ASSERT_TRUE(got.ParseFromArray(msg.data(), static_cast<int>(msg.size())));
  EXPECT_EQ(got.frame(), 7);
  EXPECT_FALSE(bad.recv(msg));
}

// A subscriber that never reads must not hold the stream up: every frame set is sent (or,
// with a full queue, dropped and counted), and a second subscriber still gets the newest.
TEST(LiveStream, ASubscriberThatNeverReadsHoldsNothingUp) {
  LiveStreamOptions o;
  o.protobuf_endpoint = "tcp://127.0.0.1:*";
  o.insecure = true;
  o.send_hwm = 10;
  auto stream = LiveStream::Start(o);
  ASSERT_TRUE(stream.ok());
  const std::string ep = (*stream)->endpoints()[0];
  zmq::context_t ctx(1);
  zmq::socket_t stuck(ctx, zmq::socket_type::sub);
  stuck.set(zmq::sockopt::rcvhwm, 10);
  stuck.set(zmq::sockopt::rcvbuf, 4096);
  stuck.set(zmq::sockopt::subscribe, "");
  stuck.connect(ep);
  ASSERT_TRUE(WaitFor([&] { return (*stream)->stats().subscribers == 1; }, 10));
  constexpr int kFrames = 5000;
  for (int k = 0; k < kFrames; ++k) (*stream)->Publish(MakeFrame(k, 100));  // ~10 KB each
  ASSERT_TRUE(WaitFor(
      [&] {
        const LiveStreamStats s = (*stream)->stats();
        return s.published + s.dropped == kFrames;
      },
      60));
  zmq::socket_t live = Subscriber(ctx, ep);
  ASSERT_TRUE(WaitFor([&] { return (*stream)->stats().subscribers == 2; }, 10));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  (*stream)->Publish(MakeFrame(kFrames, 1));
  zmq::message_t msg;
  ASSERT_TRUE(live.recv(msg));
  stream::StreamFrame got;
  ASSERT_TRUE(got.ParseFromArray(msg.data(), static_cast<int>(msg.size())));
  EXPECT_EQ(got.frame(), kFrames);
}

struct OscReceived {
  std::vector<std::pair<std::string, std::vector<double>>> messages;
};

int OnOsc(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* user) {
  auto* r = static_cast<OscReceived*>(user);
  std::vector<double> values;
  // liblo's arguments sit in the packet at 4-byte alignment, but lo_arg is a union with
  // 8-byte members: reading argv[i]->i is a misaligned access (UBSan). Copy the bytes.
  for (int i = 0; i < argc; ++i) {
    const char* at = reinterpret_cast<const char*>(argv[i]);
    if (types[i] == 'i') {
      int32_t v;
      std::memcpy(&v, at, sizeof v);
      values.push_back(v);
    }
    if (types[i] == 'f') {
      float v;
      std::memcpy(&v, at, sizeof v);
      values.push_back(v);
    }
    if (types[i] == 's') values.push_back(static_cast<double>(std::string(at).size()));
  }
  r->messages.emplace_back(path, values);
  return 0;
}

TEST(LiveStream, OscBundlesCarryEveryMarkerAndBody) {
  lo_server server = lo_server_new_with_proto(nullptr, LO_UDP, nullptr);
  ASSERT_NE(server, nullptr);
  OscReceived received;
  lo_server_add_method(server, nullptr, nullptr, OnOsc, &received);
  LiveStreamOptions o;
  o.osc_target = "127.0.0.1:" + std::to_string(lo_server_get_port(server));
  auto stream = LiveStream::Start(o);
  ASSERT_TRUE(stream.ok()) << stream.status().message();
  // 60 markers: more than one datagram, so the bundle is split, each part headed by the
  // frame message.
  (*stream)->Publish(MakeFrame(5, 60));
  const int64_t end = MonotonicNs() + 5'000'000'000;
  size_t markers = 0;
  while (markers < 60 && MonotonicNs() < end) {
    lo_server_recv_noblock(server, 50);
    markers = 0;
    for (const auto& [path, v] : received.messages) markers += path == "/ocelli/marker";
  }
  ASSERT_EQ(markers, 60u);
  const StreamFrameData want = MakeFrame(5, 60);
  size_t frames = 0, bodies = 0, k = 0;
  for (const auto& [path, v] : received.messages) {
    if (path == "/ocelli/frame") {
      ++frames;
      ASSERT_EQ(v.size(), 4u);
      EXPECT_EQ(v[0], 5);
      EXPECT_EQ(v[2], 60);
      EXPECT_EQ(v[3], 1);
    } else if (path == "/ocelli/marker") {
      const Marker3d& m = want.tracked.markers[k++];
      ASSERT_EQ(v.size(), 5u);
      EXPECT_EQ(v[0], m.id.value);
      EXPECT_NEAR(v[1], m.p_in_world.x(), 1e-4);
      EXPECT_NEAR(v[3], m.p_in_world.z(), 1e-4);
      EXPECT_EQ(v[4], m.predicted ? 1 : 0);
    } else if (path == "/ocelli/body") {
      ++bodies;
      ASSERT_EQ(v.size(), 11u);
      EXPECT_NEAR(v[3], 8.0, 1e-6);  // z = 3 + frame
    }
  }
  EXPECT_GT(frames, 1u);  // split
  EXPECT_EQ(bodies, 1u);
  // The stream first: its thread may still be sending, and TSan saw the receiver's
  // socket closed while it did (liblo's sendto on that descriptor, no order between).
  stream->reset();
  lo_server_free(server);
}

// Found by fuzz/stream_frame_fuzzer: a frame with a body name that is not UTF-8 was
// refused, after libprotobuf had printed an ERROR line for it to stderr (one per frame).
TEST(StreamEncoding, InvalidUtf8IsRefusedQuietly) {
  stream::StreamFrame frame;
  frame.set_version(1);
  frame.add_bodies()->set_name(std::string("wand\xff\xfe"));
  std::string bytes;
  {
    google::protobuf::LogSilencer silence;  // serialising complains too
    bytes = frame.SerializeAsString();
  }
  testing::internal::CaptureStderr();
  Result<StreamFrameData> r = DecodeStreamProtobuf(bytes.data(), bytes.size());
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(printed, "");
}

// Found by fuzz/stream_frame_fuzzer: a JSON frame whose integer field held 1e42 reached
// nlohmann's unchecked get<int>() (undefined behaviour, UBSan: outside the range of int).
// Every integer field must be a JSON integer in its range: a named error otherwise, and
// the frame our encoder writes still reads back.
TEST(StreamEncoding, JsonIntegersOutOfRangeAreRefused) {
  StreamFrameData in;
  in.frame = 42;
  in.cameras = 4;
  Marker3d m;
  m.id = MarkerId(7);
  m.n_cameras = 3;
  in.tracked.markers.push_back(m);
  const nlohmann::json good = nlohmann::json::parse(EncodeStreamJson(in));
  Result<StreamFrameData> back = DecodeStreamJson(good.dump());
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->frame, 42);
  EXPECT_EQ(back->cameras, 4);
  EXPECT_EQ(back->tracked.markers.at(0).n_cameras, 3);

  struct Bad {
    const char* what;
    std::function<void(nlohmann::json*)> edit;
  };
  const std::vector<Bad> cases = {
      {"cameras", [](nlohmann::json* j) { (*j)["cameras"] = 1e42; }},
      {"cameras", [](nlohmann::json* j) { (*j)["cameras"] = int64_t{1} << 40; }},
      {"cameras", [](nlohmann::json* j) { (*j)["cameras"] = -1; }},
      {"cameras_missing", [](nlohmann::json* j) { (*j)["cameras_missing"] = 2.5; }},
      {"frame", [](nlohmann::json* j) { (*j)["frame"] = 1e42; }},
      {"frame", [](nlohmann::json* j) { (*j)["frame"] = "42"; }},
      {"version", [](nlohmann::json* j) { (*j)["version"] = 1e42; }},
      {"dropped_before", [](nlohmann::json* j) { (*j)["dropped_before"] = -3; }},
      {"n_cameras", [](nlohmann::json* j) { (*j)["markers"][0]["n_cameras"] = 1e300; }},
      {"id", [](nlohmann::json* j) { (*j)["markers"][0]["id"] = 18446744073709551615u; }},
  };
  for (const Bad& c : cases) {
    nlohmann::json j = good;
    c.edit(&j);
    Result<StreamFrameData> r = DecodeStreamJson(j.dump());
    ASSERT_FALSE(r.ok()) << j.dump();
    EXPECT_NE(r.status().message().find(c.what), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace ocelli
