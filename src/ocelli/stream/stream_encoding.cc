#include "ocelli/stream/stream_encoding.h"

#include <google/protobuf/stubs/logging.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "ocelli/io/json_number.h"
#include "ocelli/proto/stream.pb.h"

namespace ocelli {
namespace {

void SetVector(const Eigen::Vector3d& v, stream::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

nlohmann::json VectorJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

OscArg Int(int64_t v) {
  OscArg a;
  a.type = 'i';
  a.i = static_cast<int32_t>(static_cast<uint32_t>(v));  // OSC int32: wraps
  return a;
}
OscArg Float(double v) {
  OscArg a;
  a.type = 'f';
  a.f = static_cast<float>(v);
  return a;
}
OscArg String(const std::string& v) {
  OscArg a;
  a.type = 's';
  a.s = v;
  return a;
}

Eigen::Vector3d FromProto(const stream::Vector3& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Vector3d FromJson(const nlohmann::json& v) {
  if (!v.is_array() || v.size() != 3) throw std::invalid_argument("expected [x, y, z]");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

}  // namespace

Result<StreamFrameData> DecodeStreamProtobuf(const void* data, size_t size) {
  stream::StreamFrame in;
  // Quiet: libprotobuf would print an ERROR per string with invalid UTF-8 (the Status
  // says it once).
  google::protobuf::LogSilencer silence;
  if (size > static_cast<size_t>(std::numeric_limits<int>::max()) ||
      !in.ParseFromArray(data, static_cast<int>(size)))
    return Status::InvalidArgument("not a stream frame (protobuf StreamFrame)");
  if (in.version() != 1)
    return Status::InvalidArgument("stream frame version " + std::to_string(in.version()) +
                                   ", this reader knows 1");
  StreamFrameData f;
  f.frame = in.frame();
  f.time_s = in.time_s();
  f.exposure_ns = in.exposure_ns();
  f.sent_unix_ns = in.sent_unix_ns();
  f.sent_monotonic_ns = in.sent_monotonic_ns();
  f.cameras = in.cameras();
  f.cameras_missing = in.cameras_missing();
  f.dropped_before = in.dropped_before();
  for (const stream::StreamMarker& m : in.markers()) {
    Marker3d o;
    o.id = MarkerId(m.id());
    o.p_in_world = FromProto(m.position_mm());
    o.filtered_p_in_world = FromProto(m.filtered_position_mm());
    o.velocity_mm_per_s = FromProto(m.velocity_mm_per_s());
    o.covariance = Eigen::Matrix3d::Identity() * m.position_sd_mm() * m.position_sd_mm();
    o.n_cameras = m.n_cameras();
    o.residual_px = m.residual_px();
    o.predicted = m.predicted();
    f.tracked.markers.push_back(o);
  }
  for (const stream::StreamBody& b : in.bodies()) {
    BodyPose o;
    o.name = b.name();
    o.world_from_body_translation = FromProto(b.position_mm());
    o.world_from_body_rotation = Eigen::Quaterniond(b.orientation().w(), b.orientation().x(),
                                                    b.orientation().y(), b.orientation().z());
    o.rmse_mm = b.rmse_mm();
    o.n_markers = b.n_markers();
    o.predicted = b.predicted();
    for (int64_t id : b.marker_ids()) o.marker_ids.push_back(MarkerId(id));
    if (b.covariance_size() == 36) {
      for (int i = 0; i < 36; ++i) o.covariance(i / 6, i % 6) = b.covariance(i);
    }
    f.tracked.bodies.push_back(o);
  }
  return f;
}

Result<StreamFrameData> DecodeStreamJson(const std::string& text) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (!j.is_object() || JsonIntegerAt<int64_t>(j, "version", 0) != 1)
      return Status::InvalidArgument("not a version 1 stream frame (JSON)");
    StreamFrameData f;
    if (!j.contains("frame")) throw std::invalid_argument("frame: missing");
    f.frame = JsonIntegerAt<int64_t>(j, "frame", 0);
    f.time_s = j.at("time_s").get<double>();
    f.exposure_ns = JsonIntegerAt<int64_t>(j, "exposure_ns", 0);
    f.sent_unix_ns = JsonIntegerAt<int64_t>(j, "sent_unix_ns", 0);
    f.sent_monotonic_ns = JsonIntegerAt<int64_t>(j, "sent_monotonic_ns", 0);
    f.cameras = JsonIntegerAt<int>(j, "cameras", 0, 0);
    f.cameras_missing = JsonIntegerAt<int>(j, "cameras_missing", 0, 0);
    f.dropped_before = JsonIntegerAt<uint64_t>(j, "dropped_before", 0);
    for (const nlohmann::json& m : j.at("markers")) {
      Marker3d o;
      if (!m.is_object() || !m.contains("id")) throw std::invalid_argument("marker id: missing");
      o.id = MarkerId(JsonIntegerAt<int64_t>(m, "id", 0));
      o.p_in_world = FromJson(m.at("position_mm"));
      o.filtered_p_in_world = FromJson(m.at("filtered_position_mm"));
      o.velocity_mm_per_s = FromJson(m.at("velocity_mm_per_s"));
      const double sd = m.value("position_sd_mm", 0.0);
      o.covariance = Eigen::Matrix3d::Identity() * sd * sd;
      o.n_cameras = JsonIntegerAt<int>(m, "n_cameras", 0, 0);
      o.residual_px = m.value("residual_px", 0.0);
      o.predicted = m.value("predicted", false);
      f.tracked.markers.push_back(o);
    }
    for (const nlohmann::json& b : j.at("bodies")) {
      BodyPose o;
      o.name = b.at("name").get<std::string>();
      o.world_from_body_translation = FromJson(b.at("position_mm"));
      const nlohmann::json& q = b.at("orientation_wxyz");
      if (!q.is_array() || q.size() != 4) throw std::invalid_argument("expected [w, x, y, z]");
      o.world_from_body_rotation = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(),
                                                      q[2].get<double>(), q[3].get<double>());
      o.rmse_mm = b.value("rmse_mm", 0.0);
      o.n_markers = JsonIntegerAt<int>(b, "n_markers", 0, 0);
      o.predicted = b.value("predicted", false);
      for (const nlohmann::json& id : b.at("marker_ids")) {
        int64_t v = 0;
        if (!JsonToInteger(id, &v)) throw std::invalid_argument("marker_ids: expected integers");
        o.marker_ids.push_back(MarkerId(v));
      }
      f.tracked.bodies.push_back(o);
    }
    return f;
  } catch (const std::exception& e) {
    return Status::InvalidArgument(std::string("not a stream frame (JSON): ") + e.what());
  }
}

std::string EncodeStreamProtobuf(const StreamFrameData& in) {
  stream::StreamFrame out;
  out.set_version(1);
  out.set_frame(in.frame);
  out.set_time_s(in.time_s);
  out.set_exposure_ns(in.exposure_ns);
  out.set_sent_unix_ns(in.sent_unix_ns);
  out.set_sent_monotonic_ns(in.sent_monotonic_ns);
  out.set_cameras(in.cameras);
  out.set_cameras_missing(in.cameras_missing);
  out.set_dropped_before(in.dropped_before);
  out.mutable_markers()->Reserve(static_cast<int>(in.tracked.markers.size()));
  for (const Marker3d& m : in.tracked.markers) {
    stream::StreamMarker* o = out.add_markers();
    o->set_id(m.id.value);
    SetVector(m.p_in_world, o->mutable_position_mm());
    SetVector(m.filtered_p_in_world, o->mutable_filtered_position_mm());
    SetVector(m.velocity_mm_per_s, o->mutable_velocity_mm_per_s());
    o->set_position_sd_mm(std::sqrt(std::max(0.0, m.covariance.diagonal().maxCoeff())));
    o->set_n_cameras(m.n_cameras);
    o->set_residual_px(m.residual_px);
    o->set_predicted(m.predicted);
  }
  for (const BodyPose& b : in.tracked.bodies) {
    stream::StreamBody* o = out.add_bodies();
    o->set_name(b.name);
    SetVector(b.world_from_body_translation, o->mutable_position_mm());
    stream::Quaternion* q = o->mutable_orientation();
    q->set_w(b.world_from_body_rotation.w());
    q->set_x(b.world_from_body_rotation.x());
    q->set_y(b.world_from_body_rotation.y());
    q->set_z(b.world_from_body_rotation.z());
    o->set_rmse_mm(b.rmse_mm);
    o->set_n_markers(b.n_markers);
    o->set_predicted(b.predicted);
    for (MarkerId id : b.marker_ids) o->add_marker_ids(id.value);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) o->add_covariance(b.covariance(r, c));
  }
  return out.SerializeAsString();
}

std::string EncodeStreamJson(const StreamFrameData& in) {
  nlohmann::json j;
  j["version"] = 1;
  j["frame"] = in.frame;
  j["time_s"] = in.time_s;
  j["exposure_ns"] = in.exposure_ns;
  j["sent_unix_ns"] = in.sent_unix_ns;
  j["sent_monotonic_ns"] = in.sent_monotonic_ns;
  j["cameras"] = in.cameras;
  j["cameras_missing"] = in.cameras_missing;
  j["dropped_before"] = in.dropped_before;
  nlohmann::json markers = nlohmann::json::array();
  for (const Marker3d& m : in.tracked.markers) {
    markers.push_back(
        {{"id", m.id.value},
         {"position_mm", VectorJson(m.p_in_world)},
         {"filtered_position_mm", VectorJson(m.filtered_p_in_world)},
         {"velocity_mm_per_s", VectorJson(m.velocity_mm_per_s)},
         {"position_sd_mm", std::sqrt(std::max(0.0, m.covariance.diagonal().maxCoeff()))},
         {"n_cameras", m.n_cameras},
         {"residual_px", m.residual_px},
         {"predicted", m.predicted}});
  }
  j["markers"] = std::move(markers);
  nlohmann::json bodies = nlohmann::json::array();
  for (const BodyPose& b : in.tracked.bodies) {
    const Eigen::Quaterniond& q = b.world_from_body_rotation;
    nlohmann::json ids = nlohmann::json::array();
    for (MarkerId id : b.marker_ids) ids.push_back(id.value);
    bodies.push_back({{"name", b.name},
                      {"position_mm", VectorJson(b.world_from_body_translation)},
                      {"orientation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                      {"rmse_mm", b.rmse_mm},
                      {"n_markers", b.n_markers},
                      {"predicted", b.predicted},
                      {"marker_ids", std::move(ids)}});
  }
  j["bodies"] = std::move(bodies);
  return j.dump();
}

std::vector<OscMessage> StreamOscMessages(const StreamFrameData& in) {
  std::vector<OscMessage> out;
  out.reserve(1 + in.tracked.markers.size() + in.tracked.bodies.size());
  out.push_back(
      {"/ocelli/frame",
       {Int(in.frame), Float(in.time_s), Int(static_cast<int64_t>(in.tracked.markers.size())),
        Int(static_cast<int64_t>(in.tracked.bodies.size()))}});
  for (const Marker3d& m : in.tracked.markers) {
    out.push_back({"/ocelli/marker",
                   {Int(m.id.value), Float(m.p_in_world.x()), Float(m.p_in_world.y()),
                    Float(m.p_in_world.z()), Int(m.predicted ? 1 : 0)}});
  }
  for (const BodyPose& b : in.tracked.bodies) {
    const Eigen::Quaterniond& q = b.world_from_body_rotation;
    const Eigen::Vector3d& t = b.world_from_body_translation;
    out.push_back({"/ocelli/body",
                   {String(b.name), Float(t.x()), Float(t.y()), Float(t.z()), Float(q.w()),
                    Float(q.x()), Float(q.y()), Float(q.z()), Float(b.rmse_mm), Int(b.n_markers),
                    Int(b.predicted ? 1 : 0)}});
  }
  return out;
}

}  // namespace ocelli
