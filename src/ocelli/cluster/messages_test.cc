// Wire messages: every body survives Encode/Decode bit for bit, and every kind of bad
// frame is rejected with a message that names the peer and the fault.
#include "ocelli/cluster/messages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "ocelli/proto/ocelli.pb.h"
#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

ObservationsMsg MakeObservations(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uv(0, 640), r(2, 20), sc(0, 1);
  ObservationsMsg m;
  m.observations.camera_id = CameraId(3);
  m.observations.sequence = 1234;
  m.observations.timestamp_ns = 1'700'000'000'123'456'789;
  m.observations.exposure_us = 850.5;
  m.time_s = 41.1333333333;
  for (int i = 0; i < n; ++i) {
    Observation2d o;
    o.uv_px = DrawVector2(uv, rng);
    o.radius_px = r(rng);
    o.score = sc(rng);
    o.track_id = Track2dId(i);
    o.marker_id = i % 2 ? MarkerId(i / 2) : MarkerId();
    m.observations.observations.push_back(o);
  }
  return m;
}

Message Wrap(MessageBody body) { return Message{NodeId(2), 7, 99, std::move(body)}; }

TEST(Messages, ObservationsRoundTripExactly) {
  const ObservationsMsg in = MakeObservations(50, 1);
  Result<Message> out = Decode(Encode(Wrap(in)), "node 2");
  ASSERT_TRUE(out.ok()) << out.status().message();
  EXPECT_EQ(out->node_id, NodeId(2));
  EXPECT_EQ(out->sequence, 7u);
  EXPECT_EQ(out->sent_wall_ns, 99);
  ASSERT_EQ(out->type(), MessageType::kObservations);
  const auto& o = std::get<ObservationsMsg>(out->body);
  EXPECT_EQ(o.time_s, in.time_s);
  EXPECT_EQ(o.observations.camera_id, in.observations.camera_id);
  EXPECT_EQ(o.observations.sequence, in.observations.sequence);
  EXPECT_EQ(o.observations.timestamp_ns, in.observations.timestamp_ns);
  EXPECT_EQ(o.observations.exposure_us, in.observations.exposure_us);
  ASSERT_EQ(o.observations.observations.size(), 50u);
  for (size_t i = 0; i < 50; ++i) {
    const Observation2d& a = in.observations.observations[i];
    const Observation2d& b = o.observations.observations[i];
    // Doubles travel as IEEE-754 bits: exact equality is the contract (cluster == single process).
    EXPECT_EQ(a.uv_px, b.uv_px);
    EXPECT_EQ(a.radius_px, b.radius_px);
    EXPECT_EQ(a.score, b.score);
    EXPECT_EQ(a.track_id, b.track_id);
    EXPECT_EQ(a.marker_id, b.marker_id);
  }
}

TEST(Messages, EveryTypeRoundTrips) {
  RegisterMsg reg{{{CameraId(0), 640, 480}, {CameraId(1), 1280, 1024}}, "ocelli 0.1.0", "abc123"};
  ControlMsg ctl;
  ctl.command = ControlMsg::Command::kStart;
  ctl.parameters = {{"detector", "hough"}, {"min_cameras", "3"}};
  ctl.camera_settings = {{CameraId(1), 500, 3.0, 60}, {CameraId(2), 800, std::nullopt, 0}};
  ctl.start_wall_ns = 5;
  ctl.period_ns = 33'333'333;
  ctl.grab = true;
  ctl.grab_from_sequence = 1234;
  StatusMsg st{29.5, 3, 1, 2, {{CameraId(0), 29.5, 100, 1, 0, 99}}, 4, "parameter x: unknown"};
  ThumbnailMsg th{
      CameraId(1), 17, ThumbnailMsg::Format::kPng, 160, 120, std::string("\x89PNG\0\1", 6), true};
  std::vector<MessageBody> bodies = {reg,
                                     RegisterAckMsg{true, "", 100, 500},
                                     HeartbeatMsg{42},
                                     MakeObservations(3, 2),
                                     TriggerMsg{5, 0.1666, 77, true},
                                     ctl,
                                     st,
                                     th};
  for (const MessageBody& b : bodies) {
    Message in = Wrap(b);
    Result<Message> out = Decode(Encode(in), "node 2");
    ASSERT_TRUE(out.ok()) << MessageTypeName(in.type()) << ": " << out.status().message();
    EXPECT_EQ(out->type(), in.type());
    EXPECT_EQ(Encode(*out), Encode(in)) << MessageTypeName(in.type());
  }
  Result<Message> ctl_out = Decode(Encode(Wrap(ctl)), "x");
  const auto& c = std::get<ControlMsg>(ctl_out->body);
  EXPECT_EQ(c.parameters.at("detector"), "hough");
  EXPECT_EQ(c.camera_settings.at(0).frame_rate_hz, 60);
  EXPECT_EQ(c.camera_settings.at(0).gain_db, 3.0);
  EXPECT_FALSE(c.camera_settings.at(1).gain_db.has_value());  // absent stays absent
  EXPECT_TRUE(c.grab);
  EXPECT_EQ(c.grab_from_sequence, 1234);
  Result<Message> st_out = Decode(Encode(Wrap(st)), "x");
  EXPECT_EQ(std::get<StatusMsg>(st_out->body).controls_applied, 4u);
  EXPECT_EQ(std::get<StatusMsg>(st_out->body).control_refusal, "parameter x: unknown");
  Result<Message> th_out = Decode(Encode(Wrap(th)), "x");
  EXPECT_EQ(std::get<ThumbnailMsg>(th_out->body).data, th.data);
  EXPECT_TRUE(std::get<ThumbnailMsg>(th_out->body).full_resolution);
}

void ExpectRejected(std::string_view bytes, const std::string& needle) {
  Result<Message> r = Decode(bytes, "node 9");
  ASSERT_FALSE(r.ok()) << "accepted, expected: " << needle;
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("node 9: "), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
}

TEST(Messages, TruncatedAtEveryLengthIsRejected) {
  const std::string good = Encode(Wrap(MakeObservations(20, 3)));
  for (size_t n = 0; n < good.size(); ++n) {
    Result<Message> r = Decode(std::string_view(good).substr(0, n), "node 9");
    EXPECT_FALSE(r.ok()) << "prefix of " << n << " of " << good.size() << " bytes accepted";
  }
}

TEST(Messages, GarbageIsRejected) {
  std::mt19937_64 rng(11);
  int rejected = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string junk(1 + rng() % 300, '\0');
    for (char& c : junk) c = static_cast<char>(rng());
    rejected += Decode(junk, "node 9").ok() ? 0 : 1;
  }
  EXPECT_EQ(rejected, 2000);
  ExpectRejected("", "empty message");
}

TEST(Messages, WrongVersionAndMismatchedTypeAreRejected) {
  wire::Envelope e;
  e.ParseFromString(Encode(Wrap(HeartbeatMsg{1})));
  e.set_protocol_version(2);
  ExpectRejected(e.SerializeAsString(), "protocol version 2");
  e.set_protocol_version(kProtocolVersion);
  e.set_type(wire::TRIGGER);
  ExpectRejected(e.SerializeAsString(), "does not match its body heartbeat");
  e.set_type(wire::HEARTBEAT);
  e.clear_heartbeat();
  ExpectRejected(e.SerializeAsString(), "without a body");
}

TEST(Messages, AbsurdSizesAreRejected) {
  ExpectRejected(std::string(kMaxMessageBytes + 1, 'x'), "at most 4194304");
  ObservationsMsg big = MakeObservations(0, 4);
  wire::Envelope e;
  e.ParseFromString(Encode(Wrap(big)));
  for (size_t i = 0; i < kMaxDetections + 1; ++i)
    e.mutable_observations()->add_detections()->set_radius_px(3);
  ExpectRejected(e.SerializeAsString(), "10001 detections (at most 10000)");
  RegisterMsg reg;
  reg.cameras.push_back({CameraId(0), 100000, 480});
  wire::Envelope r;
  r.set_protocol_version(kProtocolVersion);
  r.set_type(wire::REGISTER);
  r.set_end_mark(0x0CE11100u);
  auto* c = r.mutable_register_()->add_cameras();
  c->set_width(100000);
  c->set_height(480);
  ExpectRejected(r.SerializeAsString(), "image size 100000x480");
}

TEST(Messages, NonFiniteAndNegativeValuesAreRejected) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    void (*mutate)(wire::Detection*);
    const char* needle;
  };
  const Case cases[] = {
      {[](wire::Detection* d) { d->set_u_px(std::numeric_limits<double>::quiet_NaN()); },
       "detection 4: u_px is not finite"},
      {[](wire::Detection* d) { d->set_v_px(std::numeric_limits<double>::infinity()); },
       "detection 4: v_px is not finite"},
      {[](wire::Detection* d) { d->set_radius_px(-1); }, "radius_px"},
      {[](wire::Detection* d) { d->set_track2d_id(-5); }, "id below -1"},
  };
  for (const Case& c : cases) {
    wire::Envelope e;
    e.ParseFromString(Encode(Wrap(MakeObservations(10, 5))));
    c.mutate(e.mutable_observations()->mutable_detections(4));
    ExpectRejected(e.SerializeAsString(), c.needle);
  }
  wire::Envelope e;
  e.ParseFromString(Encode(Wrap(MakeObservations(1, 6))));
  e.mutable_observations()->set_time_s(nan);
  ExpectRejected(e.SerializeAsString(), "time_s is not finite");
  e.mutable_observations()->set_time_s(0);
  e.mutable_observations()->set_exposure_us(inf);
  ExpectRejected(e.SerializeAsString(), "exposure_us");
  e.mutable_observations()->set_exposure_us(0);
  e.mutable_observations()->set_camera_id(-3);
  ExpectRejected(e.SerializeAsString(), "camera id must be >= 0");
  // Invalid values built in C++ are bugs: Encode refuses them.
  ObservationsMsg bad = MakeObservations(1, 7);
  bad.observations.observations[0].uv_px.x() = nan;
  EXPECT_NE(Validate(Wrap(bad)), "");
  EXPECT_THROW(Encode(Wrap(bad)), CheckError);
}

// Found by fuzz/cluster_message_fuzzer: a CONTROL whose parameter value is not UTF-8 was
// rejected, but libprotobuf printed an ERROR line to stderr for it first, one per
// message: a peer could flood the main's log past its rate-limited rejections.
TEST(Messages, InvalidUtf8IsRejectedWithoutALogLine) {
  std::string bytes;
  ASSERT_TRUE(ReadTextFile(
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/cluster_message/control-invalid-utf8",
      &bytes));
  testing::internal::CaptureStderr();
  Result<Message> r = Decode(bytes, "node 9");
  const std::string printed = testing::internal::GetCapturedStderr();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("node 9: not a protocol message"), std::string::npos)
      << r.status().message();
  EXPECT_EQ(printed, "");
}

}  // namespace
}  // namespace ocelli
