#include "ocelli/app/pipeline_roles.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "ocelli/app/tracker_config.h"
#include "ocelli/util/check.h"
#include "ocelli/util/time.h"

namespace ocelli {

PipelineNodeCameras::PipelineNodeCameras(std::unique_ptr<FrameSource> source, const Rig& rig,
                                         const CameraStageOptions& options)
    : source_(std::move(source)) {
  OCELLI_CHECK(source_ != nullptr);
  for (CameraId id : source_->cameras()) {
    const Camera* cam = rig.Find(id);
    OCELLI_CHECK_MSG(cam != nullptr, "camera " << id << " of the source is not in the rig");
    info_.push_back({id, cam->width, cam->height});
    stages_.emplace_back(*cam, options);
  }
}

std::vector<std::string> PipelineNodeCameras::ApplyControl(
    const std::map<std::string, std::string>& parameters,
    const std::vector<CameraSettings>& settings) {
  std::vector<std::string> refused;
  if (!parameters.empty() && !stages_.empty()) {
    CameraStageOptions next = stages_.front().options();
    const std::string* tracker_yaml = nullptr;  // the whole settings file (the control app's)
    for (const auto& entry : parameters) {
      // Named references, not a structured binding: the lambda below captures them, which
      // clang before 16 (the sanitizer and fuzz builds) does not allow for bindings.
      const std::string& key = entry.first;
      const std::string& value = entry.second;
      if (key == "tracker") {
        tracker_yaml = &value;
        continue;
      }
      auto number = [&](double* out) {
        try {
          size_t used = 0;
          const double v = std::stod(value, &used);
          if (used != value.size() || !std::isfinite(v)) throw std::invalid_argument(value);
          *out = v;
        } catch (const std::exception&) {
          refused.push_back("parameter " + key + ": '" + value + "' is not a number");
        }
      };
      if (key == "camera_stage.detector") {
        next.detector = value;
      } else if (key == "camera_stage.min_radius_px") {
        number(&next.min_radius_px);
      } else if (key == "camera_stage.max_radius_px") {
        number(&next.max_radius_px);
      } else if (key == "camera_stage.sphere_radius_mm") {
        number(&next.sphere_radius_mm);
      } else if (key == "camera_stage.threshold") {
        if (!ThresholdModeFromName(value, &next.blob.threshold_mode)) {
          refused.push_back("parameter " + key + ": '" + value +
                            "' is none of auto, adaptive, fixed");
        }
      } else if (key == "camera_stage.fixed_threshold") {
        double t = next.blob.fixed_threshold;
        number(&t);
        next.blob.fixed_threshold = static_cast<int>(std::lround(t));
      } else {
        refused.push_back("parameter " + key +
                          ": unknown (tracker, camera_stage.detector, min_radius_px, "
                          "max_radius_px, sphere_radius_mm, threshold, fixed_threshold)");
      }
    }
    if (tracker_yaml) {
      // Detection and 2-D tracking from the settings (the main's part is the main's).
      TrackerOptions t;
      t.camera = next;
      if (Status st = ReadTrackerYaml(*tracker_yaml, "tracker settings", &t); !st.ok()) {
        refused.push_back("parameter tracker: " + st.message());
        return refused;
      }
      next = t.camera;
    }
    // All cameras or none: a value refused by one stage is refused by all.
    const CameraStageOptions before = stages_.front().options();
    for (size_t i = 0; i < stages_.size(); ++i) {
      if (std::string e = stages_[i].SetOptions(next); !e.empty()) {
        refused.push_back("parameters refused, the previous ones kept: " + e);
        for (size_t j = 0; j < i; ++j) stages_[j].SetOptions(before);
        break;
      }
    }
  }
  for (const CameraSettings& c : settings) {
    CameraSettingsChange change;
    change.camera_id = c.camera_id;
    if (c.exposure_us > 0) change.exposure_us = c.exposure_us;
    if (c.gain_db) change.gain_db = *c.gain_db;
    if (c.frame_rate_hz > 0) change.frame_rate_hz = c.frame_rate_hz;
    if (Status s = source_->ApplySettings(change); !s.ok()) refused.push_back(s.message());
  }
  return refused;
}

NodeCameras::Output PipelineNodeCameras::Process(int64_t sequence, double, bool want_images) {
  Output out;
  std::vector<CapturedFrame> frames = source_->Capture(sequence);
  for (size_t i = 0; i < frames.size() && i < stages_.size(); ++i) {
    const CapturedFrame& f = frames[i];
    if (!f.status.ok() || f.image.empty()) continue;  // not visible this trigger
    // A frame of another size or kind than the rig's camera (a file replaced, a camera
    // reconfigured) is not visible this trigger, said once a while: the camera stage
    // takes only the rig's size, and one bad frame must not end the camera's stream.
    const CameraInfo& want = info_[i];
    if (f.image.type() != CV_8UC1 || f.image.cols != want.width || f.image.rows != want.height) {
      if (bad_frame_log_.Admit("camera " + std::to_string(want.camera_id.value), MonotonicNs())) {
        spdlog::warn("camera {}: frame {} is {}x{} ({} channels), the rig says {}x{} grey: skipped",
                     want.camera_id.value, sequence, f.image.cols, f.image.rows, f.image.channels(),
                     want.width, want.height);
      }
      continue;
    }
    ObservationsMsg m;
    m.observations = stages_[i].Process(f.image, sequence, f.time_s, f.timestamp_ns);
    m.observations.camera_id = f.camera_id;
    m.observations.sequence = sequence;
    m.observations.timestamp_ns = f.timestamp_ns;
    m.observations.exposure_us = f.exposure_us;
    m.time_s = f.time_s;
    out.observations.push_back(std::move(m));
    if (want_images) out.images.emplace_back(f.camera_id, f.image);
  }
  return out;
}

ReplayNodeCameras::ReplayNodeCameras(NodeCameras& inner, int64_t frames, bool loop)
    : info_(inner.cameras()), loop_(loop) {
  if (inner.num_frames() >= 0) frames = std::min(frames, inner.num_frames());
  for (int64_t k = 0; k < frames; ++k) frames_.push_back(inner.Process(k, 0, false).observations);
  loop_ = loop_ && !frames_.empty();
}

NodeCameras::Output ReplayNodeCameras::Process(int64_t sequence, double time_s, bool) {
  Output out;
  if (sequence < 0) return out;
  const int64_t n = static_cast<int64_t>(frames_.size());
  if (!loop_) {
    if (sequence < n) out.observations = frames_[sequence];
    return out;
  }
  out.observations = frames_[sequence % n];
  for (ObservationsMsg& m : out.observations) {
    m.observations.sequence = sequence;
    m.observations.timestamp_ns = static_cast<int64_t>(std::llround(time_s * 1e9));
    m.time_s = time_s;
  }
  return out;
}

FrameSetProcessor MakeMainStageProcessor(const Rig& rig, const MainStageOptions& options) {
  auto stage = std::make_shared<MainStage>(rig, options);
  return [stage](const FrameSet& in) {
    FrameSet set = in;
    const Rig& r = stage->rig();
    std::stable_sort(set.cameras.begin(), set.cameras.end(),
                     [&](const CameraObservations& a, const CameraObservations& b) {
                       return r.IndexOf(a.camera_id) < r.IndexOf(b.camera_id);
                     });
    TrackedSet out;
    out.markers = stage->Process(set);
    out.bodies = stage->last_bodies();
    return out;
  };
}

Result<SimSetup> LoadSimSetup(const std::string& scenario_spec, const CameraStageOptions& base,
                              double sphere_radius_mm) {
  Result<Scenario> scenario = LoadScenario(scenario_spec);
  if (!scenario.ok()) return scenario.status();
  if (scenario->IsBoard()) {
    return Status::InvalidArgument(scenario_spec + ": a board scenario has no markers to track");
  }
  SimSetup setup;
  setup.camera = base;
  if (sphere_radius_mm >= 0) {
    setup.camera.sphere_radius_mm = sphere_radius_mm;
  } else if (!scenario->bodies.empty()) {
    setup.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
  } else if (scenario->replay) {
    setup.camera.sphere_radius_mm = scenario->replay_radius_mm;
  }
  if (std::string e = setup.camera.Validate(); !e.empty()) return Status::InvalidArgument(e);
  setup.scenario = std::make_shared<const Scenario>(std::move(*scenario));
  return setup;
}

std::string RigHash(const Rig& rig) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  };
  for (const Camera& c : rig.cameras) {
    mix(&c.camera_id.value, sizeof(c.camera_id.value));
    const int model = static_cast<int>(c.model_id);
    mix(&model, sizeof(model));
    mix(&c.width, sizeof(c.width));
    mix(&c.height, sizeof(c.height));
    for (double p : c.params) mix(&p, sizeof(p));
    const Eigen::Matrix4d m = c.cam_from_world.ToMatrix4();
    mix(m.data(), sizeof(double) * 16);
  }
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace ocelli
