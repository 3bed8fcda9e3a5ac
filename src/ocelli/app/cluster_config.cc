#include "ocelli/app/cluster_config.h"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>
#include <sstream>

#include "ocelli/app/pipeline_roles.h"
#include "ocelli/app/run_outputs.h"
#include "ocelli/app/tracker_config.h"
#include "ocelli/bodies/body_definition.h"
#include "ocelli/camera/rig.h"
#include "ocelli/capture/recorded_source.h"
#include "ocelli/capture/sim_source.h"
#include "ocelli/io/yaml_reader.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

// Camera ids, each >= 0.
void GetCameras(YamlReader& r, const YAML::Node& map, const std::string& path,
                const std::string& key, std::vector<CameraId>* out) {
  std::vector<int64_t> ids;
  r.Get(map, path, key, &ids);
  for (int64_t id : ids) {
    if (id < 0) return r.Fail(map[key], YamlReader::Join(path, key), "camera ids must be >= 0");
    out->push_back(CameraId(id));
  }
}

}  // namespace

Result<NodeConfig> ReadNodeConfig(const std::string& path) {
  Result<YAML::Node> root = LoadYamlFile(path);
  if (!root.ok()) return root.status();
  const YAML::Node& y = *root;
  YamlReader r(path);
  NodeConfig c;
  int64_t node_id = -1;
  r.Get(y, "", "node_id", &node_id, true);
  c.node.node_id = NodeId(node_id);
  r.Get(y, "", "main", &c.node.main_endpoint, true);
  r.Get(y, "", "insecure", &c.node.insecure);
  std::string key_path, main_pub_path;
  r.GetPath(y, "", "key", &key_path);
  r.GetPath(y, "", "main_public_key", &main_pub_path);
  r.Get(y, "", "source", &c.source, true);
  if (StartsWith(c.source, "sim:") && !StartsWith(c.source, "sim:builtin:") &&
      fs::path(c.source.substr(4)).is_relative()) {
    c.source =
        "sim:" + (fs::path(path).parent_path() / c.source.substr(4)).lexically_normal().string();
  }
  GetCameras(r, y, "", "cameras", &c.cameras);
  r.GetPath(y, "", "rig", &c.rig_path);
  for (const char* kind : {"dir:", "video:"}) {
    const size_t n = std::string(kind).size();
    if (StartsWith(c.source, kind) && fs::path(c.source.substr(n)).is_relative()) {
      c.source =
          kind + (fs::path(path).parent_path() / c.source.substr(n)).lexically_normal().string();
    }
  }
  if (YAML::Node a = r.Child(y, "", "aravis")) {
    std::vector<std::string> devices;
    r.GetStrings(a, "aravis.", "devices", &devices);
    r.Get(a, "aravis.", "follower_trigger", &c.aravis.follower_trigger);
    r.Get(a, "aravis.", "width", &c.aravis.width);
    r.Get(a, "aravis.", "height", &c.aravis.height);
    r.Get(a, "aravis.", "exposure_us", &c.aravis.exposure_us);
    r.Get(a, "aravis.", "gain_db", &c.aravis.gain_db);
    r.Get(a, "aravis.", "buffers", &c.aravis.buffers);
    r.Get(a, "aravis.", "timeout_ms", &c.aravis.timeout_ms);
    r.Get(a, "aravis.", "reopen_after_failures", &c.aravis.reopen_after_failures);
    r.Get(a, "aravis.", "fake_interface", &c.aravis.enable_fake_interface);
    r.CheckUnknown(a, "aravis.");
    if (r.ok() && devices.size() != c.cameras.size()) {
      r.Fail("aravis.devices", "one device per entry of 'cameras' (" +
                                   std::to_string(c.cameras.size()) + "), got " +
                                   std::to_string(devices.size()));
    }
    for (size_t i = 0; r.ok() && i < devices.size(); ++i)
      c.aravis.cameras.push_back({devices[i], c.cameras[i]});
  }
  r.Get(y, "", "seed", &c.seed);
  r.Get(y, "", "sphere_radius_mm", &c.sphere_radius_mm);
  r.Get(y, "", "heartbeat_ms", &c.node.heartbeat_ms);
  r.Get(y, "", "main_timeout_ms", &c.node.main_timeout_ms);
  r.Get(y, "", "status_interval_ms", &c.node.status_interval_ms);
  r.Get(y, "", "thumbnail_interval_ms", &c.node.thumbnail_interval_ms);
  std::string on_main_end = "exit";
  r.Get(y, "", "on_main_end", &on_main_end);
  if (r.ok() && on_main_end != "exit" && on_main_end != "wait") {
    r.Fail(y["on_main_end"], "on_main_end", "'" + on_main_end + "' is neither exit nor wait");
  }
  c.node.exit_when_main_ends = on_main_end == "exit";
  r.Get(y, "", "replay_frames", &c.replay_frames);
  r.Get(y, "", "replay_loop", &c.replay_loop);
  int64_t trigger_queue = static_cast<int64_t>(c.node.trigger_queue);
  int64_t send_queue = static_cast<int64_t>(c.node.send_queue);
  r.Get(y, "", "trigger_queue", &trigger_queue);
  r.Get(y, "", "send_queue", &send_queue);
  // The tracker settings (its detection and 2-D tracking are the node's part); the older
  // camera_stage section, read after them, overrides their three keys.
  if (YAML::Node t = r.Child(y, "", "tracker")) {
    TrackerOptions tracker;
    ReadTrackerOptions(r, t, "tracker.", &tracker);
    c.camera_stage = tracker.camera;
  }
  if (YAML::Node cs = r.Child(y, "", "camera_stage")) {
    r.Get(cs, "camera_stage.", "detector", &c.camera_stage.detector);
    r.Get(cs, "camera_stage.", "min_radius_px", &c.camera_stage.min_radius_px);
    r.Get(cs, "camera_stage.", "max_radius_px", &c.camera_stage.max_radius_px);
    r.CheckUnknown(cs, "camera_stage.");
  }
  r.CheckUnknown(y, "");
  if (!r.ok()) return Status::InvalidArgument(r.error());
  if (trigger_queue < 1 || send_queue < 1)
    return Status::InvalidArgument(path + ": queues must be >= 1");
  c.node.trigger_queue = static_cast<size_t>(trigger_queue);
  c.node.send_queue = static_cast<size_t>(send_queue);
  const bool live = c.source == "aravis";
  if (!StartsWith(c.source, "sim:") && !StartsWith(c.source, "dir:") &&
      !StartsWith(c.source, "video:") && !live) {
    return Status::InvalidArgument(
        path + ": source: '" + c.source +
        "' is none of sim:builtin:NAME, sim:FILE, dir:DIR, video:DIR, aravis");
  }
  if (live) {
    if (c.aravis.cameras.empty()) {
      return Status::InvalidArgument(path +
                                     ": source: aravis needs aravis.devices (one per camera)");
    }
    if (std::string e = c.aravis.Validate(); !e.empty())
      return Status::InvalidArgument(path + ": " + e);
    if (c.rig_path.empty()) return Status::InvalidArgument(path + ": source: aravis needs 'rig'");
  }
  if (c.cameras.empty() &&
      (live || StartsWith(c.source, "dir:") || StartsWith(c.source, "video:"))) {
    return Status::InvalidArgument(path + ": cameras: give this node's camera ids");
  }
  if (!c.node.insecure) {
    if (key_path.empty() || main_pub_path.empty()) {
      return Status::InvalidArgument(
          path + ": key and main_public_key are required unless insecure: true");
    }
    Result<CurveKeyPair> keys = ReadKeyPair(key_path);
    if (!keys.ok()) return Status::InvalidArgument(path + ": key: " + keys.status().message());
    c.node.keys = *keys;
    Result<std::string> pub = ReadPublicKey(main_pub_path);
    if (!pub.ok())
      return Status::InvalidArgument(path + ": main_public_key: " + pub.status().message());
    c.node.main_public_key = *pub;
  }
  if (std::string e = c.node.Validate(); !e.empty())
    return Status::InvalidArgument(path + ": " + e);
  return c;
}

Result<MainConfig> ReadMainConfig(const std::string& path) {
  Result<YAML::Node> root = LoadYamlFile(path);
  if (!root.ok()) return root.status();
  const YAML::Node& y = *root;
  YamlReader r(path);
  MainConfig c;
  r.GetStrings(y, "", "bind", &c.main.bind_endpoints);
  r.Get(y, "", "insecure", &c.main.insecure);
  std::string key_path, allowed_path;
  r.GetPath(y, "", "key", &key_path);
  r.GetPath(y, "", "allowed_keys", &allowed_path);
  r.GetPath(y, "", "scenario", &c.scenario);
  r.GetPath(y, "", "rig", &c.rig_path);
  r.GetPath(y, "", "bodies", &c.bodies_path);
  r.Get(y, "", "frames", &c.main.num_frames);
  GetCameras(r, y, "", "wait_for_cameras", &c.main.wait_for_cameras);
  double deadline_ms = c.main.assembler.deadline_ns * 1e-6;
  r.Get(y, "", "deadline_ms", &deadline_ms);
  double max_deadline_ms = c.main.assembler.max_deadline_ns * 1e-6;
  r.Get(y, "", "max_deadline_ms", &max_deadline_ms);
  r.Get(y, "", "heartbeat_ms", &c.main.heartbeat_ms);
  r.Get(y, "", "offline_after_ms", &c.main.offline_after_ms);
  r.GetPath(y, "", "out", &c.out_dir);
  r.GetStrings(y, "", "formats", &c.formats);
  r.GetPath(y, "", "status_out", &c.status_out);
  // node id -> the allow-list name of its key
  if (YAML::Node nk = r.Child(y, "", "node_keys")) {
    if (!nk.IsMap()) {
      r.Fail(nk, "node_keys", "expected a mapping of node id to key name ({1: node1, 2: node2})");
    } else {
      for (const auto& kv : nk) {
        int64_t id = 0;
        std::string name;
        try {
          id = kv.first.as<int64_t>();
          name = kv.second.as<std::string>();
        } catch (const YAML::Exception&) {
          r.Fail(kv.first, "node_keys", "expected node id: key name");
          break;
        }
        if (!c.main.node_keys.emplace(id, name).second) {
          r.Fail(kv.first, "node_keys", "node " + std::to_string(id) + " given twice");
          break;
        }
      }
    }
  }
  // The tracker settings; correspondence, reconstruction and 3-D tracking are the main's
  // part.
  if (YAML::Node t = r.Child(y, "", "tracker")) {
    TrackerOptions tracker;
    ReadTrackerOptions(r, t, "tracker.", &tracker);
    c.main_stage = tracker.main;
  }
  if (YAML::Node t = r.Child(y, "", "trigger")) {
    std::string mode = "sequence";
    r.Get(t, "trigger.", "mode", &mode);
    if (mode == "sequence") {
      c.main.trigger_mode = TriggerMode::kSequence;
    } else if (mode == "free-running") {
      c.main.trigger_mode = TriggerMode::kFreeRunning;
    } else {
      r.Fail("trigger.mode", "'" + mode + "' is neither 'sequence' nor 'free-running'");
    }
    r.Get(t, "trigger.", "rate_hz", &c.main.rate_hz);
    r.Get(t, "trigger.", "max_in_flight", &c.main.max_in_flight);
    int64_t primary = c.main.primary_camera.value;
    r.Get(t, "trigger.", "primary_camera", &primary);
    c.main.primary_camera = CameraId(primary);
    r.CheckUnknown(t, "trigger.");
  }
  std::string stream_allowed_path;
  bool stream_insecure_given = false;
  if (const YAML::Node s = r.Child(y, "", "stream")) {
    r.Get(s, "stream.", "protobuf", &c.stream.protobuf_endpoint);
    r.Get(s, "stream.", "json", &c.stream.json_endpoint);
    r.Get(s, "stream.", "osc", &c.stream.osc_target);
    stream_insecure_given = s.IsMap() && static_cast<bool>(s["insecure"]);
    r.Get(s, "stream.", "insecure", &c.stream.insecure);
    r.GetPath(s, "stream.", "allowed_keys", &stream_allowed_path);
    int64_t queue = static_cast<int64_t>(c.stream.queue_frames);
    r.Get(s, "stream.", "queue_frames", &queue);
    if (queue < 1 || queue > 100'000) {
      r.Fail(s["queue_frames"], "stream.queue_frames", "must be 1..100000");
    } else {
      c.stream.queue_frames = static_cast<size_t>(queue);
    }
    r.Get(s, "stream.", "send_hwm", &c.stream.send_hwm);
    r.CheckUnknown(s, "stream.");
  }
  r.CheckUnknown(y, "");
  if (!r.ok()) return Status::InvalidArgument(r.error());
  if (!(deadline_ms > 0) || !(deadline_ms <= 3'600'000))
    return Status::InvalidArgument(path + ": deadline_ms: must be > 0 and at most an hour");
  if (!(max_deadline_ms >= 0) || !(max_deadline_ms <= 3'600'000))
    return Status::InvalidArgument(path + ": max_deadline_ms: must be 0 .. an hour");
  if (c.main.num_frames < 0 || c.main.num_frames > kMaxFrames) {
    return Status::InvalidArgument(path + ": frames: must be 0.." + std::to_string(kMaxFrames) +
                                   " (0: the scenario's, or until stopped)");
  }
  if (!(c.main.rate_hz >= 0) || !(c.main.rate_hz <= 100'000))
    return Status::InvalidArgument(path + ": trigger.rate_hz: must be 0..100000");
  if (Status s = ValidateOutputFormats(c.formats); !s.ok()) {
    return Status::InvalidArgument(path + ": formats: " + s.message());
  }
  c.main.assembler.deadline_ns = static_cast<int64_t>(deadline_ms * 1e6);
  c.main.assembler.max_deadline_ns = static_cast<int64_t>(max_deadline_ms * 1e6);
  if (c.scenario.empty() == c.rig_path.empty()) {
    return Status::InvalidArgument(path + ": give exactly one of 'scenario' and 'rig'");
  }
  if (!c.main.insecure) {
    if (key_path.empty() || allowed_path.empty()) {
      return Status::InvalidArgument(path +
                                     ": key and allowed_keys are required unless insecure: true");
    }
    Result<CurveKeyPair> keys = ReadKeyPair(key_path);
    if (!keys.ok()) return Status::InvalidArgument(path + ": key: " + keys.status().message());
    c.main.keys = *keys;
    Result<std::vector<AllowedKey>> allowed = ReadAllowList(allowed_path);
    if (!allowed.ok())
      return Status::InvalidArgument(path + ": allowed_keys: " + allowed.status().message());
    c.main.allowed_nodes = *allowed;
    if (c.main.node_keys.empty()) {
      spdlog::warn("{}: no node_keys: each node id is bound to the first key it registers with",
                   path);
    }
  }
  // The stream is as secure as the cluster unless it says otherwise; CURVE uses the
  // main's key pair and an allow-list of its own (subscribers are not nodes).
  if (!stream_insecure_given) c.stream.insecure = c.main.insecure;
  if (c.stream.enabled() && !c.stream.insecure &&
      !(c.stream.protobuf_endpoint.empty() && c.stream.json_endpoint.empty())) {
    if (c.main.insecure) {
      return Status::InvalidArgument(
          path + ": stream: a CURVE stream needs the main's key (key:), or stream.insecure: true");
    }
    if (stream_allowed_path.empty()) {
      return Status::InvalidArgument(
          path +
          ": stream.allowed_keys: required for a CURVE stream (the subscribers' keys), "
          "or stream.insecure: true on loopback");
    }
    Result<std::vector<AllowedKey>> allowed = ReadAllowList(stream_allowed_path);
    if (!allowed.ok())
      return Status::InvalidArgument(path + ": stream.allowed_keys: " + allowed.status().message());
    c.stream.allowed_subscribers = *allowed;
    c.stream.keys = c.main.keys;
  }
  if (c.stream.enabled()) {
    if (std::string e = c.stream.Validate(); !e.empty())
      return Status::InvalidArgument(path + ": stream: " + e);
  }
  if (std::string e = c.main.Validate(); e.rfind("node_keys", 0) == 0)
    return Status::InvalidArgument(path + ": " + e);
  if (!c.bodies_path.empty()) {
    Result<std::vector<BodyDefinition>> bodies = ReadBodiesYaml(c.bodies_path);
    if (!bodies.ok())
      return Status::InvalidArgument(path + ": bodies: " + bodies.status().message());
    c.main_stage.bodies = *bodies;
  }
  if (std::string e = c.main_stage.Validate(); !e.empty())
    return Status::InvalidArgument(path + ": " + e);
  return c;
}

namespace {

// A node reading recorded frames (dir:, video:) or live cameras (aravis): the rig from
// its file, the camera stage from the config.
Result<std::unique_ptr<NodeCameras>> MakeRecordedOrLiveCameras(const NodeConfig& config,
                                                               std::string* calibration_hash) {
  std::unique_ptr<FrameSource> source;
  std::string folder;
  if (IsRecordedSourceSpec(config.source)) {
    auto recorded = OpenRecordedSource(config.source, 0, config.cameras);
    if (!recorded.ok()) return recorded.status();
    folder = recorded->folder;
    source = std::move(recorded->source);
  }
  const std::string rig_path =
      !config.rig_path.empty() ? config.rig_path : (fs::path(folder) / "rig.yaml").string();
  Result<Rig> rig = ReadRig(rig_path);
  if (!rig.ok()) return rig.status();
  for (CameraId id : config.cameras) {
    if (rig->Find(id) == nullptr) {
      return Status::InvalidArgument(rig_path + ": has no camera " + std::to_string(id.value) +
                                     " (listed in the node's cameras)");
    }
  }
  CameraStageOptions stage = config.camera_stage;
  if (config.sphere_radius_mm >= 0) stage.sphere_radius_mm = config.sphere_radius_mm;
  if (std::string e = stage.Validate(); !e.empty()) return Status::InvalidArgument(e);
  if (!source) {  // live cameras, opened once the rig and the stage are known to be good
    auto a = AravisSource::Open(config.aravis);
    if (!a.ok()) return a.status();
    source = std::move(*a);
  }
  if (source->cameras() != config.cameras) {
    return Status::InvalidArgument(config.source +
                                   ": the files hold other cameras than the node's list");
  }
  if (calibration_hash != nullptr) *calibration_hash = RigHash(*rig);
  return std::unique_ptr<NodeCameras>(
      std::make_unique<PipelineNodeCameras>(std::move(source), *rig, stage));
}

}  // namespace

Result<std::unique_ptr<NodeCameras>> MakeNodeCameras(const NodeConfig& config,
                                                     std::string* calibration_hash) {
  if (!StartsWith(config.source, "sim:"))
    return MakeRecordedOrLiveCameras(config, calibration_hash);
  Result<SimSetup> setup =
      LoadSimSetup(config.source.substr(4), config.camera_stage, config.sphere_radius_mm);
  if (!setup.ok()) return setup.status();
  Result<std::unique_ptr<SimSource>> source =
      SimSource::Create(setup->scenario, config.cameras, config.seed);
  if (!source.ok()) return source.status();
  if (calibration_hash != nullptr) *calibration_hash = RigHash(setup->scenario->rig);
  auto cameras = std::make_unique<PipelineNodeCameras>(std::move(*source), setup->scenario->rig,
                                                       setup->camera);
  if (config.replay_frames > 0) {
    return std::unique_ptr<NodeCameras>(
        std::make_unique<ReplayNodeCameras>(*cameras, config.replay_frames, config.replay_loop));
  }
  return std::unique_ptr<NodeCameras>(std::move(cameras));
}

}  // namespace ocelli
