#include "ocelli/cluster/messages.h"

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/stubs/logging.h>

#include <cmath>
#include <sstream>

#include "ocelli/proto/ocelli.pb.h"
#include "ocelli/util/check.h"

namespace ocelli {
namespace {

constexpr uint32_t kEndMark = 0x0CE11100u;

template <typename... Parts>
std::string Cat(const Parts&... parts) {
  std::ostringstream os;
  (os << ... << parts);
  return os.str();
}

bool Finite(double v) { return std::isfinite(v); }

std::string CheckCameraInfo(const CameraInfo& c) {
  if (!c.camera_id.valid() || c.camera_id.value < 0) return "camera id must be >= 0";
  if (c.width <= 0 || c.width > kMaxImageSide || c.height <= 0 || c.height > kMaxImageSide) {
    return Cat("camera ", c.camera_id.value, ": image size ", c.width, "x", c.height,
               " outside 1..", kMaxImageSide);
  }
  return "";
}

std::string CheckBody(const RegisterMsg& m) {
  if (m.cameras.empty()) return "register: no cameras";
  if (m.cameras.size() > kMaxCamerasPerNode) {
    return Cat("register: ", m.cameras.size(), " cameras (at most ", kMaxCamerasPerNode, ")");
  }
  for (size_t i = 0; i < m.cameras.size(); ++i) {
    std::string e = CheckCameraInfo(m.cameras[i]);
    if (!e.empty()) return "register: " + e;
    for (size_t j = 0; j < i; ++j) {
      if (m.cameras[j].camera_id == m.cameras[i].camera_id) {
        return Cat("register: camera ", m.cameras[i].camera_id.value, " listed twice");
      }
    }
  }
  if (m.software_version.size() > 256 || m.calibration_hash.size() > 256) {
    return "register: version or calibration hash longer than 256 bytes";
  }
  return "";
}

std::string CheckBody(const RegisterAckMsg& m) {
  if (m.reason.size() > 4096) return "register_ack: reason longer than 4096 bytes";
  return "";
}

std::string CheckBody(const HeartbeatMsg&) { return ""; }

std::string CheckBody(const ObservationsMsg& m) {
  const CameraObservations& o = m.observations;
  if (!o.camera_id.valid() || o.camera_id.value < 0) return "observations: camera id must be >= 0";
  if (o.sequence < 0) return Cat("observations: negative trigger sequence ", o.sequence);
  if (!Finite(o.exposure_us) || o.exposure_us < 0) return "observations: bad exposure_us";
  if (!Finite(m.time_s)) return "observations: time_s is not finite";
  if (o.observations.size() > kMaxDetections) {
    return Cat("observations: camera ", o.camera_id.value, ": ", o.observations.size(),
               " detections (at most ", kMaxDetections, ")");
  }
  for (size_t i = 0; i < o.observations.size(); ++i) {
    const Observation2d& d = o.observations[i];
    const char* bad = nullptr;
    if (!Finite(d.uv_px.x()))
      bad = "u_px is not finite";
    else if (!Finite(d.uv_px.y()))
      bad = "v_px is not finite";
    else if (!Finite(d.radius_px) || d.radius_px < 0)
      bad = "radius_px is not a finite number >= 0";
    else if (!Finite(d.score))
      bad = "score is not finite";
    else if (std::abs(d.uv_px.x()) > 1e6 || std::abs(d.uv_px.y()) > 1e6)
      bad = "u/v beyond 1e6 px";
    else if (d.track_id.value < -1 || d.marker_id.value < -1)
      bad = "id below -1";
    if (bad != nullptr) {
      return Cat("observations: camera ", o.camera_id.value, ": detection ", i, ": ", bad);
    }
  }
  return "";
}

std::string CheckBody(const TriggerMsg& m) {
  if (m.sequence < 0) return Cat("trigger: negative sequence ", m.sequence);
  if (!Finite(m.time_s)) return "trigger: time_s is not finite";
  return "";
}

std::string CheckBody(const ControlMsg& m) {
  if (m.parameters.size() > kMaxParameters) return "control: too many parameters";
  for (const auto& [k, v] : m.parameters) {
    if (k.empty() || k.size() > 128 || v.size() > 4096) return "control: bad parameter '" + k + "'";
  }
  if (m.camera_settings.size() > kMaxCamerasPerNode) return "control: too many camera settings";
  if (m.grab && m.grab_from_sequence < 0) {
    return Cat("control: grab from negative sequence ", m.grab_from_sequence);
  }
  for (const CameraSettings& c : m.camera_settings) {
    if (!Finite(c.exposure_us) || (c.gain_db && !Finite(*c.gain_db)) || !Finite(c.frame_rate_hz) ||
        c.exposure_us < 0 || c.frame_rate_hz < 0) {
      return Cat("control: camera ", c.camera_id.value, ": bad settings");
    }
  }
  if (m.period_ns < 0) return "control: negative period";
  return "";
}

std::string CheckBody(const StatusMsg& m) {
  if (!Finite(m.fps) || m.fps < 0) return "status: bad fps";
  if (m.cameras.size() > kMaxCamerasPerNode) return "status: too many cameras";
  if (m.control_refusal.size() > 4096) return "status: control refusal longer than 4096 bytes";
  for (const CameraStatusMsg& c : m.cameras) {
    if (!Finite(c.fps) || c.fps < 0) return Cat("status: camera ", c.camera_id.value, ": bad fps");
  }
  return "";
}

std::string CheckBody(const ThumbnailMsg& m) {
  if (m.data.size() > kMaxThumbnailBytes) return "thumbnail: image larger than 2 MiB";
  if (m.width <= 0 || m.height <= 0 || m.width > kMaxImageSide || m.height > kMaxImageSide) {
    return "thumbnail: bad size";
  }
  if (m.format != ThumbnailMsg::Format::kJpeg && m.format != ThumbnailMsg::Format::kPng) {
    return "thumbnail: unknown format";
  }
  return "";
}

// ---- C++ -> wire ----------------------------------------------------------------

void ToWire(const RegisterMsg& m, wire::Envelope* e) {
  wire::Register* r = e->mutable_register_();
  for (const CameraInfo& c : m.cameras) {
    wire::CameraInfo* w = r->add_cameras();
    w->set_camera_id(c.camera_id.value);
    w->set_width(c.width);
    w->set_height(c.height);
  }
  r->set_software_version(m.software_version);
  r->set_calibration_hash(m.calibration_hash);
}
void ToWire(const RegisterAckMsg& m, wire::Envelope* e) {
  wire::RegisterAck* r = e->mutable_register_ack();
  r->set_accepted(m.accepted);
  r->set_reason(m.reason);
  r->set_heartbeat_interval_ms(m.heartbeat_interval_ms);
  r->set_offline_after_ms(m.offline_after_ms);
}
void ToWire(const HeartbeatMsg& m, wire::Envelope* e) {
  e->mutable_heartbeat()->set_monotonic_ns(m.monotonic_ns);
}
void ToWire(const ObservationsMsg& m, wire::Envelope* e) {
  wire::Observations* w = e->mutable_observations();
  const CameraObservations& o = m.observations;
  w->set_trigger_sequence(o.sequence);
  w->set_camera_id(o.camera_id.value);
  w->set_timestamp_ns(o.timestamp_ns);
  w->set_exposure_us(o.exposure_us);
  w->set_time_s(m.time_s);
  w->mutable_detections()->Reserve(static_cast<int>(o.observations.size()));
  for (const Observation2d& d : o.observations) {
    wire::Detection* wd = w->add_detections();
    wd->set_u_px(d.uv_px.x());
    wd->set_v_px(d.uv_px.y());
    wd->set_radius_px(d.radius_px);
    wd->set_score(d.score);
    wd->set_track2d_id(d.track_id.value);
    wd->set_marker_id(d.marker_id.value);
  }
}
void ToWire(const TriggerMsg& m, wire::Envelope* e) {
  wire::Trigger* w = e->mutable_trigger();
  w->set_sequence(m.sequence);
  w->set_time_s(m.time_s);
  w->set_trigger_wall_ns(m.trigger_wall_ns);
  w->set_fire(m.fire);
}
void ToWire(const ControlMsg& m, wire::Envelope* e) {
  wire::Control* w = e->mutable_control();
  w->set_command(static_cast<wire::Control_Command>(m.command));
  for (const auto& [k, v] : m.parameters) (*w->mutable_parameters())[k] = v;
  for (const CameraSettings& c : m.camera_settings) {
    wire::CameraSettings* s = w->add_camera_settings();
    s->set_camera_id(c.camera_id.value);
    s->set_exposure_us(c.exposure_us);
    if (c.gain_db) s->set_gain_db(*c.gain_db);
    s->set_frame_rate_hz(c.frame_rate_hz);
  }
  w->set_start_wall_ns(m.start_wall_ns);
  w->set_period_ns(m.period_ns);
  w->set_grab(m.grab);
  w->set_grab_from_sequence(m.grab_from_sequence);
}
void ToWire(const StatusMsg& m, wire::Envelope* e) {
  wire::Status* w = e->mutable_status();
  w->set_fps(m.fps);
  w->set_drops(m.drops);
  w->set_send_queue_depth(m.send_queue_depth);
  w->set_trigger_queue_depth(m.trigger_queue_depth);
  w->set_controls_applied(m.controls_applied);
  w->set_control_refusal(m.control_refusal);
  for (const CameraStatusMsg& c : m.cameras) {
    wire::CameraStatus* s = w->add_cameras();
    s->set_camera_id(c.camera_id.value);
    s->set_fps(c.fps);
    s->set_frames(c.frames);
    s->set_drops(c.drops);
    s->set_queue_depth(c.queue_depth);
    s->set_last_sequence(c.last_sequence);
  }
}
void ToWire(const ThumbnailMsg& m, wire::Envelope* e) {
  wire::Thumbnail* w = e->mutable_thumbnail();
  w->set_camera_id(m.camera_id.value);
  w->set_sequence(m.sequence);
  w->set_format(static_cast<wire::Thumbnail_Format>(m.format));
  w->set_width(m.width);
  w->set_height(m.height);
  w->set_data(m.data);
  w->set_full_resolution(m.full_resolution);
}

// ---- wire -> C++ ----------------------------------------------------------------

MessageBody FromWire(const wire::Envelope& e) {
  switch (e.body_case()) {
    case wire::Envelope::kRegister: {
      RegisterMsg m;
      for (const wire::CameraInfo& c : e.register_().cameras()) {
        m.cameras.push_back({CameraId(c.camera_id()), c.width(), c.height()});
      }
      m.software_version = e.register_().software_version();
      m.calibration_hash = e.register_().calibration_hash();
      return m;
    }
    case wire::Envelope::kRegisterAck: {
      const wire::RegisterAck& w = e.register_ack();
      return RegisterAckMsg{w.accepted(), w.reason(), w.heartbeat_interval_ms(),
                            w.offline_after_ms()};
    }
    case wire::Envelope::kHeartbeat:
      return HeartbeatMsg{e.heartbeat().monotonic_ns()};
    case wire::Envelope::kObservations: {
      const wire::Observations& w = e.observations();
      ObservationsMsg m;
      m.observations.camera_id = CameraId(w.camera_id());
      m.observations.sequence = w.trigger_sequence();
      m.observations.timestamp_ns = w.timestamp_ns();
      m.observations.exposure_us = w.exposure_us();
      m.time_s = w.time_s();
      m.observations.observations.reserve(w.detections_size());
      for (const wire::Detection& d : w.detections()) {
        Observation2d o;
        o.uv_px = Eigen::Vector2d(d.u_px(), d.v_px());
        o.radius_px = d.radius_px();
        o.score = d.score();
        o.track_id = Track2dId(d.track2d_id());
        o.marker_id = MarkerId(d.marker_id());
        m.observations.observations.push_back(o);
      }
      return m;
    }
    case wire::Envelope::kTrigger: {
      const wire::Trigger& w = e.trigger();
      return TriggerMsg{w.sequence(), w.time_s(), w.trigger_wall_ns(), w.fire()};
    }
    case wire::Envelope::kControl: {
      const wire::Control& w = e.control();
      ControlMsg m;
      m.command = static_cast<ControlMsg::Command>(w.command());
      for (const auto& [k, v] : w.parameters()) m.parameters[k] = v;
      for (const wire::CameraSettings& s : w.camera_settings()) {
        CameraSettings c;
        c.camera_id = CameraId(s.camera_id());
        c.exposure_us = s.exposure_us();
        if (s.has_gain_db()) c.gain_db = s.gain_db();
        c.frame_rate_hz = s.frame_rate_hz();
        m.camera_settings.push_back(c);
      }
      m.start_wall_ns = w.start_wall_ns();
      m.period_ns = w.period_ns();
      m.grab = w.grab();
      m.grab_from_sequence = w.grab_from_sequence();
      return m;
    }
    case wire::Envelope::kStatus: {
      const wire::Status& w = e.status();
      StatusMsg m;
      m.fps = w.fps();
      m.drops = w.drops();
      m.send_queue_depth = w.send_queue_depth();
      m.trigger_queue_depth = w.trigger_queue_depth();
      m.controls_applied = w.controls_applied();
      m.control_refusal = w.control_refusal();
      for (const wire::CameraStatus& c : w.cameras()) {
        m.cameras.push_back({CameraId(c.camera_id()), c.fps(), c.frames(), c.drops(),
                             c.queue_depth(), c.last_sequence()});
      }
      return m;
    }
    case wire::Envelope::kThumbnail: {
      const wire::Thumbnail& w = e.thumbnail();
      ThumbnailMsg m;
      m.camera_id = CameraId(w.camera_id());
      m.sequence = w.sequence();
      m.format = static_cast<ThumbnailMsg::Format>(w.format());
      m.width = w.width();
      m.height = w.height();
      m.data = w.data();
      m.full_resolution = w.full_resolution();
      return m;
    }
    case wire::Envelope::BODY_NOT_SET:
      break;
  }
  OCELLI_CHECK_MSG(false, "FromWire called without a body");
}

}  // namespace

const char* MessageTypeName(MessageType type) {
  switch (type) {
    case MessageType::kRegister:
      return "register";
    case MessageType::kRegisterAck:
      return "register_ack";
    case MessageType::kHeartbeat:
      return "heartbeat";
    case MessageType::kObservations:
      return "observations";
    case MessageType::kTrigger:
      return "trigger";
    case MessageType::kControl:
      return "control";
    case MessageType::kStatus:
      return "status";
    case MessageType::kThumbnail:
      return "thumbnail";
  }
  return "unknown";
}

MessageType Message::type() const {
  // The variant's alternatives are listed in MessageType order.
  return static_cast<MessageType>(body.index() + 1);
}

std::string Validate(const Message& message) {
  if (message.node_id.value < 0) return "negative node id";
  return std::visit([](const auto& b) { return CheckBody(b); }, message.body);
}

std::string Encode(const Message& message) {
  const std::string error = Validate(message);
  OCELLI_CHECK_MSG(error.empty(), "encoding an invalid message: " << error);
  wire::Envelope e;
  e.set_protocol_version(kProtocolVersion);
  e.set_type(static_cast<wire::MessageType>(message.type()));
  e.set_node_id(message.node_id.value);
  e.set_sequence(message.sequence);
  e.set_sent_wall_ns(message.sent_wall_ns);
  std::visit([&](const auto& b) { ToWire(b, &e); }, message.body);
  e.set_end_mark(kEndMark);
  // Deterministic: map entries (control parameters) in key order, so equal messages
  // give equal bytes (recordings, tests).
  std::string out;
  {
    google::protobuf::io::StringOutputStream stream(&out);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    OCELLI_CHECK(e.SerializeToCodedStream(&coded));
  }
  return out;
}

Result<Message> Decode(std::string_view bytes, std::string_view peer) {
  auto fail = [&](const std::string& what) {
    return Status::InvalidArgument(Cat(peer, ": ", what));
  };
  if (bytes.size() > kMaxMessageBytes) {
    return fail(Cat("message of ", bytes.size(), " bytes (at most ", kMaxMessageBytes, ")"));
  }
  if (bytes.empty()) return fail("empty message");
  wire::Envelope e;
  // libprotobuf prints an ERROR line to stderr for every string field with invalid UTF-8
  // before the parse fails: unsilenced, a hostile peer floods the log past the main's
  // rate-limited rejections. The Status says what was wrong, once.
  google::protobuf::LogSilencer silence;
  if (!e.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    return fail(Cat("not a protocol message (", bytes.size(), " bytes of garbage or truncated)"));
  }
  if (e.protocol_version() != kProtocolVersion) {
    return fail(Cat("protocol version ", e.protocol_version(), " (this is version ",
                    kProtocolVersion, ")"));
  }
  if (e.end_mark() != kEndMark) return fail("truncated message (end mark missing)");
  if (e.body_case() == wire::Envelope::BODY_NOT_SET) return fail("message without a body");
  const int body_type = static_cast<int>(e.body_case()) - wire::Envelope::kRegister + 1;
  if (static_cast<int>(e.type()) != body_type) {
    return fail(Cat("type ", static_cast<int>(e.type()), " does not match its body ",
                    MessageTypeName(static_cast<MessageType>(body_type))));
  }
  if (e.has_control() && !wire::Control_Command_IsValid(e.control().command())) {
    return fail("control: unknown command");
  }
  Message m;
  m.node_id = NodeId(e.node_id());
  m.sequence = e.sequence();
  m.sent_wall_ns = e.sent_wall_ns();
  // Count limits before copying, so an absurd message costs nothing more.
  if (e.has_observations() &&
      static_cast<size_t>(e.observations().detections_size()) > kMaxDetections) {
    return fail(Cat("observations: camera ", e.observations().camera_id(), ": ",
                    e.observations().detections_size(), " detections (at most ", kMaxDetections,
                    ")"));
  }
  m.body = FromWire(e);
  const std::string error = Validate(m);
  if (!error.empty()) return fail(error);
  return m;
}

}  // namespace ocelli
