#include "ocelli/server/main_backend.h"

#include <chrono>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "ocelli/app/pipeline_roles.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/app/tracker_config.h"
#include "ocelli/calib/calibration_result.h"
#include "ocelli/detect/blob_detector.h"
#include "ocelli/server/calibration_session.h"
#include "ocelli/util/time.h"

namespace ocelli {

// How long a calibration capture waits for every online camera's full frame: frames come
// at the trigger rate, a full image crosses a LAN in milliseconds.
constexpr int64_t kGrabTimeoutMs = 3000;

using nlohmann::json;

namespace {

json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The parameters the nodes' camera stages take live (PipelineNodeCameras::ApplyControl),
// with what the page needs to offer them.
struct ParameterSpec {
  const char* name;
  const char* type;  // number | integer | choice
  double min, max;
  std::vector<std::string> choices;
  const char* description;
};

const std::vector<ParameterSpec>& Specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      {"camera_stage.detector",
       "choice",
       0,
       0,
       {"fast", "hough"},
       "sphere detector: fast (threshold + components + sub-pixel fit) or hough (the papers' "
       "circular Hough transform)"},
      {"camera_stage.threshold",
       "choice",
       0,
       0,
       {"auto", "adaptive", "fixed"},
       "how the fast detector thresholds the image"},
      {"camera_stage.fixed_threshold", "integer", 0, 254, {}, "grey level of the fixed threshold"},
      {"camera_stage.min_radius_px", "number", 0.5, 500, {}, "smallest imaged sphere radius, px"},
      {"camera_stage.max_radius_px", "number", 1, 1000, {}, "largest imaged sphere radius, px"},
      {"camera_stage.sphere_radius_mm",
       "number",
       0,
       1000,
       {},
       "sphere radius for the perspective centre correction, mm (0: off)"},
  };
  return kSpecs;
}

std::string FormatNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string Base64(const std::string& in) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t n = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += kAlphabet[n & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t n = uint8_t(in[i]) << 16;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t n = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += '=';
  }
  return out;
}

}  // namespace

// The camera_stage.* shortcuts of the parameters panel, as the options give them.
std::map<std::string, std::string> QuickParameters(const CameraStageOptions& c) {
  return {{"camera_stage.detector", c.detector},
          {"camera_stage.threshold", std::string(ThresholdModeName(c.blob.threshold_mode))},
          {"camera_stage.fixed_threshold", std::to_string(c.blob.fixed_threshold)},
          {"camera_stage.min_radius_px", FormatNumber(c.min_radius_px)},
          {"camera_stage.max_radius_px", FormatNumber(c.max_radius_px)},
          {"camera_stage.sphere_radius_mm", FormatNumber(c.sphere_radius_mm)}};
}

MainBackend::MainBackend(const MainBackendOptions& options)
    : options_(options),
      recorder_({options.recordings_dir, options.frame_rate_hz}),
      calibration_(std::make_unique<CalibrationSession>(
          options.rig, options.scenario, options.recordings_dir,
          options.scenario.empty() ? FrameGrabber([this] { return GrabFrame(); })
                                   : FrameGrabber())),
      rig_(std::make_shared<const Rig>(options.rig)) {
  tracker_.camera = options_.camera_stage;
  tracker_.main = options_.main_stage;
}

MainBackend::~MainBackend() = default;

void MainBackend::Attach(Main* main) {
  std::lock_guard<std::mutex> lock(main_mutex_);
  main_ = main;
  stopped_ = false;
  finished_ = false;
  finish_error_.clear();
}

void MainBackend::Detach() {
  std::lock_guard<std::mutex> lock(main_mutex_);
  if (main_) last_status_ = main_->status();
  detached_wall_ns_ = WallNs();
  main_ = nullptr;
  stopped_ = true;
}

void MainBackend::Finished(const Status& written) {
  std::lock_guard<std::mutex> lock(main_mutex_);
  finished_ = true;
  finish_error_ = written.ok() ? "" : written.message();
}

void MainBackend::OnFrame(const AssembledSet& set, const TrackedSet& tracked) {
  const std::vector<Marker3d>& markers = tracked.markers;
  auto frame = std::make_shared<LiveFrame>();
  frame->sequence = set.frame_set.sequence;
  frame->time_s = set.frame_set.time_s;
  frame->out_wall_ns = WallNs();
  frame->markers.reserve(markers.size());
  for (const Marker3d& m : markers) {
    if (m.id.value > max_marker_id_.load()) max_marker_id_ = m.id.value;
    frame->markers.push_back({m.id.value, m.p_in_world.x(), m.p_in_world.y(), m.p_in_world.z(),
                              m.n_cameras, m.residual_px, m.predicted});
  }
  if (recorder_.active()) {
    std::vector<TrackRow> rows;  // as tracks.csv: only markers seen in this frame set
    AppendTrackRows(set.frame_set.sequence, set.frame_set.time_s, markers, &rows);
    recorder_.Append(rows);
  }
  {
    std::lock_guard<std::mutex> lock(recent_mutex_);
    RecentFrame& r = recent_[static_cast<size_t>(set.frame_set.sequence) % kRecentFrames];
    r.sequence = set.frame_set.sequence;
    r.frame = frame;
    r.detections.clear();
    for (const CameraObservations& c : set.frame_set.cameras) {
      std::vector<Detection2d>& d = r.detections[c.camera_id.value];
      for (const Observation2d& o : c.observations) {
        d.push_back({float(o.uv_px.x()), float(o.uv_px.y()), float(o.radius_px), o.track_id.value});
      }
    }
  }
  if (options_.publish) options_.publish(std::move(frame));
}

json MainBackend::StatusJson() {
  MainStatus s;
  bool attached = false, stopped = false, finished = false;
  std::string finish_error;
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    attached = main_ != nullptr;
    stopped = stopped_;
    finished = finished_;
    finish_error = finish_error_;
    s = attached ? main_->status() : last_status_;
  }
  // After the run, the nodes' figures are those of its end.
  const int64_t now = attached || !stopped ? WallNs() : detached_wall_ns_;
  // Once RunMain has finished, its outcome; a main that never started ends with an error.
  const char* state = attached   ? (!s.running ? "stopping"
                                    : s.paused ? "paused"
                                               : "running")
                      : finished ? (finish_error.empty() ? "finished" : "failed")
                      : stopped  ? "stopping"
                                 : "starting";
  json run = {{"state", state},
              {"error", finish_error.empty() ? json(nullptr) : json(finish_error)},
              {"paused", s.paused},
              {"triggers_sent", s.triggers_sent},
              {"frame_sets_processed", s.frame_sets_processed},
              {"frame_sets_per_s", s.fps},
              {"latency_p50_ms", s.latency_p50_ms},
              {"latency_p99_ms", s.latency_p99_ms},
              {"process_drops", s.process_drops},
              {"rejected_messages", s.rejected},
              {"rejected_unknown_peer", s.rejected_unknown_peer},
              {"refused_registrations", s.refused_registrations},
              {"refused_keys", s.refused_keys},
              {"recent_refusals", s.recent_refusals},
              {"last_reject", s.last_reject},
              {"frame_sets_complete", s.assembler.complete},
              {"frame_sets_incomplete", s.assembler.incomplete},
              {"late_observations", s.assembler.late}};
  json nodes = json::array();
  for (const NodeState& n : s.nodes) {
    json cams = json::array();
    for (const CameraInfo& c : n.cameras) {
      json cj = {{"id", c.camera_id.value}, {"width", c.width}, {"height", c.height}};
      for (const CameraStatusMsg& cs : n.last_status.cameras) {
        if (cs.camera_id != c.camera_id) continue;
        cj["fps"] = cs.fps;
        cj["frames"] = cs.frames;
        cj["drops"] = cs.drops;
        cj["queue_depth"] = cs.queue_depth;
        cj["last_sequence"] = cs.last_sequence;
      }
      cams.push_back(cj);
    }
    uint64_t sent = 0;
    {
      std::lock_guard<std::mutex> lock(main_mutex_);
      sent = controls_sent_[n.node_id.value];
    }
    nodes.push_back(
        {{"node_id", n.node_id.value},
         {"online", n.online},
         {"user", n.user},
         {"software_version", n.software_version},
         {"fps", n.last_status.fps},
         {"drops", n.last_status.drops},
         {"send_drops", n.send_drops},
         {"rejected", n.rejected},
         {"registrations", n.registrations},
         {"send_queue_depth", n.last_status.send_queue_depth},
         {"last_seen_ms_ago", n.last_seen_wall_ns > 0 ? (now - n.last_seen_wall_ns) / 1e6 : -1.0},
         {"controls_sent", sent},
         {"controls_applied", n.last_status.controls_applied},
         {"control_refusal", n.last_status.control_refusal},
         {"offline_periods", n.offline_periods.size()},
         {"cameras", cams}});
  }
  json j = {{"run", run}, {"nodes", nodes}, {"wall_ns", WallNs()}};
  j["recording"] = recorder_.ToJson()["active"];
  return j;
}

Result<GrabbedFrame> MainBackend::GrabFrame() {
  int64_t from = -1;
  std::vector<CameraId> online;
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (!main_) return Status::Unavailable("the main is not running");
    for (const NodeState& n : main_->status().nodes) {
      if (!n.online) continue;
      for (const CameraInfo& c : n.cameras) online.push_back(c.camera_id);
    }
    if (online.empty()) return Status::Unavailable("no camera is online");
    from = main_->RequestGrab();
  }
  // Every online camera's image of frame `from`, or what came of it in time: a camera
  // that misses a capture only misses that view.
  const int64_t deadline = MonotonicNs() + kGrabTimeoutMs * 1'000'000;
  std::map<CameraId, ThumbnailMsg> got;
  while (true) {
    {
      std::lock_guard<std::mutex> lock(main_mutex_);
      if (!main_) return Status::Unavailable("the main stopped during the capture");
      for (CameraId c : online) {
        std::optional<ThumbnailMsg> g = main_->grab(c);
        if (g && g->sequence >= from) got[c] = std::move(*g);
      }
    }
    if (got.size() == online.size() || MonotonicNs() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (got.empty()) {
    return Status::Unavailable("no camera sent its frame within " + std::to_string(kGrabTimeoutMs) +
                               " ms");
  }
  GrabbedFrame f;
  f.sequence = from;
  for (auto& [camera, g] : got) {
    if (g.sequence != from) continue;  // a later frame: another board pose, perhaps
    cv::Mat im =
        cv::imdecode(std::vector<uchar>(g.data.begin(), g.data.end()), cv::IMREAD_GRAYSCALE);
    if (!im.empty()) f.images.emplace_back(camera, std::move(im));
  }
  return f;
}

int64_t MainBackend::RestartMainStage(const Rig& rig, const MainStageOptions& options) {
  // The 3-D tracks start again; their IDs go on after the highest one given so far, so
  // no ID names two markers in one run or recording.
  const int64_t offset = max_marker_id_.load() + 1;
  FrameSetProcessor inner = MakeMainStageProcessor(rig, options);
  main_->SetProcessor([inner, offset](const FrameSet& set) {
    TrackedSet t = inner(set);
    for (Marker3d& x : t.markers) x.id = MarkerId(x.id.value + offset);
    for (BodyPose& b : t.bodies) {
      for (MarkerId& id : b.marker_ids)
        if (id.valid()) id = MarkerId(id.value + offset);
    }
    return t;
  });
  return offset;
}

Result<json> MainBackend::SetTrackerSettings(const json& text) {
  if (!text.is_string()) return Status::InvalidArgument("tracker_yaml: expected a string");
  std::lock_guard<std::mutex> lock(main_mutex_);
  TrackerOptions next = tracker_;
  if (Status s = ReadTrackerYaml(text.get<std::string>(), "tracker settings", &next); !s.ok())
    return s;
  if (!main_) return Status::Unavailable("the run is over: no tracker to change");
  json j = {{"sent_to_nodes", false}, {"tracker_restarted", false}};
  if (!(next.camera == tracker_.camera)) {
    // Every key (the nodes' own defaults may differ from this main's).
    ControlMsg control;
    control.parameters = {{"tracker", CompactTrackerConfigYaml(next)}};
    for (const NodeState& n : main_->status().nodes) {
      if (!n.online) continue;
      main_->SendControl(n.node_id, control);
      ++controls_sent_[n.node_id.value];
    }
    j["sent_to_nodes"] = true;
  }
  if (!(next.main == tracker_.main)) {
    j["tracker_restarted"] = true;
    j["marker_ids_from"] = RestartMainStage(*CurrentRig(), next.main);
  }
  tracker_ = next;
  last_parameter_change_ =
      std::string("tracker settings") + (j["sent_to_nodes"].get<bool>() ? ": to the nodes" : "") +
      (j["tracker_restarted"].get<bool>() ? ", the main's 3-D tracker restarted" : "");
  return j;
}

std::shared_ptr<const Rig> MainBackend::CurrentRig() {
  std::lock_guard<std::mutex> lock(rig_mutex_);
  return rig_;
}

json MainBackend::RigJson() {
  json cams = json::array();
  const std::shared_ptr<const Rig> rig = CurrentRig();
  for (const Camera& c : rig->cameras) {
    const Rigid3d world_from_cam = c.cam_from_world.Inverse();
    const Eigen::Matrix3d R = world_from_cam.rotation.toRotationMatrix();
    json rays = json::array();
    // The image corners' rays, clockwise from the top left: the frustum the page draws.
    const double w = c.width - 0.5, h = c.height - 0.5;
    for (const Eigen::Vector2d& uv : {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5),
                                      Eigen::Vector2d(w, h), Eigen::Vector2d(-0.5, h)}) {
      rays.push_back(Vec(c.WorldRayFromImg(uv).direction));
    }
    cams.push_back(
        {{"id", c.camera_id.value},
         {"width", c.width},
         {"height", c.height},
         {"model", std::string(CameraModelName(c.model_id))},
         {"params", CameraParamsJson(c)},
         {"center_in_world", Vec(c.CenterInWorld())},
         {"world_from_cam_rotation",
          {Vec(R.row(0).transpose()), Vec(R.row(1).transpose()), Vec(R.row(2).transpose())}},
         {"corner_rays_in_world", rays}});
  }
  return {{"units", "mm"}, {"cameras", cams}};
}

json MainBackend::ParametersJson() {
  json schema = json::array();
  for (const ParameterSpec& s : Specs()) {
    json j = {{"name", s.name}, {"type", s.type}, {"description", s.description}};
    if (std::string(s.type) == "choice") {
      j["choices"] = s.choices;
    } else {
      j["min"] = s.min;
      j["max"] = s.max;
    }
    schema.push_back(j);
  }
  std::lock_guard<std::mutex> lock(main_mutex_);
  json values = json::object();
  for (const auto& [k, v] : QuickParameters(tracker_.camera)) {
    const ParameterSpec* spec = nullptr;
    for (const ParameterSpec& s : Specs())
      if (k == s.name) spec = &s;
    if (spec && std::string(spec->type) != "choice") {
      values[k] = std::stod(v);
    } else {
      values[k] = v;
    }
  }
  return {{"values", values},
          {"schema", schema},
          {"tracker_yaml", TrackerConfigYaml(tracker_)},
          {"last_change", last_parameter_change_}};
}

Result<json> MainBackend::SetParameters(const json& values) {
  if (values.empty()) return Status::InvalidArgument("no parameters given");
  if (values.contains("tracker_yaml")) {
    if (values.size() != 1)
      return Status::InvalidArgument("tracker_yaml: send it alone, not with other parameters");
    return SetTrackerSettings(values["tracker_yaml"]);
  }
  std::map<std::string, std::string> next;
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    next = QuickParameters(tracker_.camera);
  }
  std::map<std::string, std::string> changed;
  for (auto it = values.begin(); it != values.end(); ++it) {
    const ParameterSpec* spec = nullptr;
    for (const ParameterSpec& s : Specs())
      if (it.key() == s.name) spec = &s;
    if (!spec) return Status::InvalidArgument("unknown parameter '" + it.key() + "'");
    const std::string type = spec->type;
    std::string text;
    if (type == "choice") {
      if (!it.value().is_string()) return Status::InvalidArgument(it.key() + ": expected a string");
      text = it.value().get<std::string>();
      if (std::find(spec->choices.begin(), spec->choices.end(), text) == spec->choices.end()) {
        std::string list;
        for (const std::string& c : spec->choices) list += (list.empty() ? "" : ", ") + c;
        return Status::InvalidArgument(it.key() + ": '" + text + "' is none of " + list);
      }
    } else {
      if (!it.value().is_number()) return Status::InvalidArgument(it.key() + ": expected a number");
      const double v = it.value().get<double>();
      if (!std::isfinite(v) || v < spec->min || v > spec->max) {
        return Status::InvalidArgument(it.key() + ": " + FormatNumber(v) + " is outside [" +
                                       FormatNumber(spec->min) + ", " + FormatNumber(spec->max) +
                                       "]");
      }
      if (type == "integer" && v != std::floor(v))
        return Status::InvalidArgument(it.key() + ": expected an integer");
      text = FormatNumber(v);
    }
    next[it.key()] = text;
    changed[it.key()] = text;
  }
  // The checks the nodes make as a whole, made here first so the page hears at once.
  if (!(std::stod(next["camera_stage.min_radius_px"]) <
        std::stod(next["camera_stage.max_radius_px"]))) {
    return Status::InvalidArgument("need camera_stage.min_radius_px < camera_stage.max_radius_px");
  }
  std::lock_guard<std::mutex> lock(main_mutex_);
  if (!main_) return Status::Unavailable("the run is over: no nodes to send parameters to");
  ControlMsg control;
  control.parameters = changed;
  // One message per node (not a broadcast) so each node's acknowledgement can be counted.
  for (const NodeState& n : main_->status().nodes) {
    if (!n.online) continue;
    main_->SendControl(n.node_id, control);
    ++controls_sent_[n.node_id.value];
  }
  // In force from now on (the shortcuts are read back from these options).
  CameraStageOptions& c = tracker_.camera;
  c.detector = next["camera_stage.detector"];
  ThresholdModeFromName(next["camera_stage.threshold"], &c.blob.threshold_mode);
  c.blob.fixed_threshold = std::stoi(next["camera_stage.fixed_threshold"]);
  c.min_radius_px = std::stod(next["camera_stage.min_radius_px"]);
  c.max_radius_px = std::stod(next["camera_stage.max_radius_px"]);
  c.sphere_radius_mm = std::stod(next["camera_stage.sphere_radius_mm"]);
  std::string summary;
  for (const auto& [k, v] : changed) summary += (summary.empty() ? "" : ", ") + k + " = " + v;
  last_parameter_change_ = summary;
  json j = {{"sent", changed}};
  return j;
}

std::optional<NodeId> MainBackend::NodeOfCamera(int64_t camera) {
  if (!main_) return std::nullopt;
  for (const NodeState& n : main_->status().nodes)
    for (const CameraInfo& c : n.cameras)
      if (c.camera_id.value == camera) return n.node_id;
  return std::nullopt;
}

Result<json> MainBackend::SetCameraSettings(int64_t camera, const json& settings) {
  if (!CurrentRig()->Find(CameraId(camera)))
    return Status::NotFound("camera " + std::to_string(camera) + " is not in the rig");
  CameraSettings c;
  c.camera_id = CameraId(camera);
  json applied = json::object();
  for (auto it = settings.begin(); it != settings.end(); ++it) {
    const std::string& k = it.key();
    if (k != "exposure_us" && k != "gain_db" && k != "frame_rate_hz") {
      return Status::InvalidArgument("unknown camera setting '" + k +
                                     "' (exposure_us, gain_db, frame_rate_hz)");
    }
    if (!it.value().is_number()) return Status::InvalidArgument(k + ": expected a number");
    const double v = it.value().get<double>();
    if (!std::isfinite(v)) return Status::InvalidArgument(k + ": not finite");
    if (k == "exposure_us") {
      if (!(v > 0 && v <= 10e6)) return Status::InvalidArgument("exposure_us must be in (0, 1e7]");
      c.exposure_us = v;
    } else if (k == "gain_db") {
      if (v < 0 || v > 100) return Status::InvalidArgument("gain_db must be in [0, 100]");
      c.gain_db = v;
    } else {
      if (!(v > 0 && v <= 10000))
        return Status::InvalidArgument("frame_rate_hz must be in (0, 10000]");
      c.frame_rate_hz = v;
    }
    applied[k] = v;
  }
  if (applied.empty()) return Status::InvalidArgument("no settings given");
  std::lock_guard<std::mutex> lock(main_mutex_);
  if (!main_) return Status::Unavailable("the run is over: no camera to set");
  std::optional<NodeId> node = NodeOfCamera(camera);
  if (!node) return Status::Unavailable("camera " + std::to_string(camera) + " is not online");
  ControlMsg control;
  control.camera_settings.push_back(c);
  main_->SendControl(*node, control);
  ++controls_sent_[node->value];
  camera_settings_[camera] = applied;
  return json{{"camera", camera}, {"node_id", node->value}, {"sent", applied}};
}

Result<json> MainBackend::RunAction(const std::string& action) {
  if (action == "pause" || action == "start") {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (!main_) return Status::Unavailable("run action '" + action + "': the main is not running");
    main_->SetPaused(action == "pause");
    return json{{"paused", action == "pause"}};
  }
  if (action != "stop") {
    return Status::InvalidArgument("run action '" + action + "': start, pause or stop");
  }
  if (!options_.request_stop) return Status::Unavailable("this run cannot be stopped from here");
  options_.request_stop();
  return json{{"state", "stopping"}};
}

Result<json> MainBackend::StartRecording(const std::string& name) {
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (!main_) return Status::Unavailable("the run is over: nothing to record");
  }
  return recorder_.Start(name);
}

Result<json> MainBackend::StopRecording() { return recorder_.Stop(); }
json MainBackend::RecordingsJson() { return recorder_.ToJson(); }

Result<DownloadFile> MainBackend::RecordingFile(const std::string& name,
                                                const std::string& format) {
  return recorder_.File(name, format);
}

Result<ImageBytes> MainBackend::Thumbnail(int64_t camera) {
  if (!CurrentRig()->Find(CameraId(camera)))
    return Status::NotFound("camera " + std::to_string(camera) + " is not in the rig");
  std::optional<ThumbnailMsg> t;
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (main_) t = main_->thumbnail(CameraId(camera));
  }
  if (!t) return Status::NotFound("no thumbnail from camera " + std::to_string(camera) + " yet");
  return ImageBytes{t->format == ThumbnailMsg::Format::kPng ? "image/png" : "image/jpeg",
                    std::move(t->data), t->sequence};
}

Result<json> MainBackend::CameraView(int64_t camera) {
  const std::shared_ptr<const Rig> rig = CurrentRig();
  const Camera* cam = rig->Find(CameraId(camera));
  if (!cam) return Status::NotFound("camera " + std::to_string(camera) + " is not in the rig");
  std::optional<ThumbnailMsg> t;
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (main_) t = main_->thumbnail(CameraId(camera));
  }
  json j = {{"camera", camera}, {"width", cam->width}, {"height", cam->height}};
  if (!t) {
    j["sequence"] = -1;
    j["image"] = nullptr;
    j["detections"] = json::array();
    j["markers"] = json::array();
    return j;
  }
  j["sequence"] = t->sequence;
  j["thumbnail_width"] = t->width;
  j["thumbnail_height"] = t->height;
  j["image"] = std::string(t->format == ThumbnailMsg::Format::kPng ? "data:image/png;base64,"
                                                                   : "data:image/jpeg;base64,") +
               Base64(t->data);
  json dets = json::array(), marks = json::array();
  std::shared_ptr<const LiveFrame> frame;
  {
    std::lock_guard<std::mutex> lock(recent_mutex_);
    const RecentFrame& r = recent_[static_cast<size_t>(t->sequence) % kRecentFrames];
    if (r.sequence == t->sequence) {
      auto it = r.detections.find(camera);
      if (it != r.detections.end()) {
        for (const Detection2d& d : it->second)
          dets.push_back({{"u", d.u_px}, {"v", d.v_px}, {"r", d.radius_px}, {"track", d.track_id}});
      }
      frame = r.frame;
    }
  }
  // The 3-D markers of the same frame set, projected: where each ID sits in this image.
  if (frame) {
    for (const LiveMarker& m : frame->markers) {
      std::optional<Eigen::Vector2d> uv =
          cam->ImgFromWorld(Eigen::Vector3d(m.x_mm, m.y_mm, m.z_mm));
      if (!uv || !cam->InImage(*uv)) continue;
      marks.push_back({{"id", m.id}, {"u", uv->x()}, {"v", uv->y()}, {"predicted", m.predicted}});
    }
  }
  j["frame_found"] = frame != nullptr;
  j["detections"] = dets;
  j["markers"] = marks;
  // A node sends a frame's thumbnail right after its observations, so the newest
  // thumbnail may show a frame set still waiting for other nodes: until that one is
  // processed, the previous complete view is the consistent answer.
  std::lock_guard<std::mutex> lock(recent_mutex_);
  if (frame) {
    last_view_[camera] = j;
  } else if (auto it = last_view_.find(camera); it != last_view_.end()) {
    return it->second;
  }
  return j;
}

json MainBackend::CalibrationJson() { return calibration_->ToJson(); }

Result<json> MainBackend::CalibrationAction(const std::string& action, const json& body) {
  if (action != "apply") return calibration_->Action(action, body);
  // The new rig must describe the running cameras: same ids and image sizes.
  std::optional<Rig> next = calibration_->calibrated_rig();
  if (!next) return Status::Unavailable("apply: run a calibration first");
  const std::shared_ptr<const Rig> now = CurrentRig();
  for (const Camera& c : now->cameras) {
    const Camera* n = next->Find(c.camera_id);
    if (!n || n->width != c.width || n->height != c.height) {
      return Status::Degenerate("apply: the calibrated rig has no camera " +
                                std::to_string(c.camera_id.value) + " of " +
                                std::to_string(c.width) + "x" + std::to_string(c.height));
    }
  }
  Result<json> r = calibration_->Action(action, body);
  if (!r.ok()) return r;
  auto rig = std::make_shared<const Rig>(*next);
  {
    std::lock_guard<std::mutex> lock(main_mutex_);
    if (main_) {
      // The 3-D tracks start again in the new frame; their IDs go on after the highest
      // one given so far, so no ID names two markers in one run or recording.
      const int64_t offset = RestartMainStage(*rig, tracker_.main);
      (*r)["tracker"] = "restarted with the new rig";
      (*r)["marker_ids_from"] = offset;
    } else {
      (*r)["tracker"] = "not running: the rig applies to the next run through the file";
    }
  }
  {
    std::lock_guard<std::mutex> lock(rig_mutex_);
    rig_ = std::move(rig);
  }
  return r;
}

}  // namespace ocelli
