#include "ocelli/stream/stream_encoding.h"

#include <nlohmann/json.hpp>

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

}  // namespace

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
