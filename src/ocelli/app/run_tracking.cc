#include "ocelli/app/run_tracking.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "ocelli/app/run_outputs.h"
#include "ocelli/bodies/body_definition.h"
#include "ocelli/capture/recorded_source.h"
#include "ocelli/capture/sim_source.h"
#include "ocelli/io/body_files.h"
#include "ocelli/pipeline/evaluation.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/track/rts_smoother.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/stats.h"
#include "ocelli/util/string_util.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;

void AppendTrackRows(int64_t frame, double time_s, const std::vector<Marker3d>& markers,
                     std::vector<TrackRow>* rows) {
  for (const Marker3d& m : markers) {
    if (m.predicted) continue;
    TrackRow r;
    r.frame = frame;
    r.time_s = time_s;
    r.id = m.id.value;
    r.p_mm = m.p_in_world;
    r.n_cameras = m.n_cameras;
    r.residual_px = m.residual_px;
    r.sd_mm = std::sqrt(std::max(m.covariance.trace() / 3.0, 0.0));
    r.filtered.p_mm = m.filtered_p_in_world;
    r.filtered.sd_mm = m.filtered_sd_mm;
    r.filtered.v_mm_per_s = m.velocity_mm_per_s;
    r.filtered.v_sd_mm_per_s = m.velocity_sd_mm_per_s;
    rows->push_back(r);
  }
}

void SmoothTrackRows(const ConstantAccelerationOptions& motion, std::vector<TrackRow>* rows) {
  std::map<int64_t, std::vector<size_t>> by_id;
  for (size_t i = 0; i < rows->size(); ++i) by_id[(*rows)[i].id].push_back(i);
  for (auto& [id, index] : by_id) {
    std::stable_sort(index.begin(), index.end(),
                     [&](size_t a, size_t b) { return (*rows)[a].time_s < (*rows)[b].time_s; });
    std::vector<double> t, r;
    std::vector<Eigen::Vector3d> z;
    for (size_t i : index) {
      const TrackRow& row = (*rows)[i];
      t.push_back(row.time_s);
      z.push_back(row.p_mm);
      // Rows without a covariance take the model's measurement noise.
      r.push_back(row.sd_mm > 0 ? row.sd_mm * row.sd_mm
                                : motion.measurement_std * motion.measurement_std);
    }
    const TrackEstimates e = FilterAndSmooth(t, z, r, motion);
    for (size_t k = 0; k < index.size(); ++k) {
      TrackRow::Estimate& s = (*rows)[index[k]].smoothed;
      s.p_mm = e.smoothed[k].position;
      s.sd_mm = e.smoothed[k].position_sd;
      s.v_mm_per_s = e.smoothed[k].velocity;
      s.v_sd_mm_per_s = e.smoothed[k].velocity_sd;
    }
  }
}

namespace {

void Summarise(const std::vector<double>& camera_s, const std::vector<double>& main_s,
               double wall_s, TrackRunResult* result) {
  nlohmann::json& j = result->summary;
  const size_t n = camera_s.size();
  double cam = 0, mainv = 0;
  std::vector<double> total;
  for (size_t i = 0; i < n; ++i) {
    cam += camera_s[i];
    mainv += main_s[i];
    total.push_back(camera_s[i] + main_s[i]);
  }
  std::set<int64_t> ids;
  for (const TrackRow& r : result->tracks) ids.insert(r.id);
  j["frames"] = n;
  j["framesets_per_s"] = (cam + mainv) > 0 ? n / (cam + mainv) : 0.0;
  j["camera_stage_ms_mean"] = n ? 1e3 * cam / n : 0.0;
  j["main_stage_ms_mean"] = n ? 1e3 * mainv / n : 0.0;
  j["latency_p50_ms"] = 1e3 * Percentile(total, 0.5);
  j["latency_p99_ms"] = 1e3 * Percentile(total, 0.99);
  j["wall_s"] = wall_s;
  j["markers"] = ids.size();
  j["track_rows"] = result->tracks.size();
  if (!result->truth.empty()) {
    const EvaluationSummary e = EvaluateTracks(result->tracks, result->truth);
    // The same rows with the filtered and the smoothed positions.
    for (const auto& [name, pick] :
         {std::pair{"filtered", &TrackRow::filtered}, std::pair{"smoothed", &TrackRow::smoothed}}) {
      std::vector<TrackRow> rows = result->tracks;
      for (TrackRow& r : rows) r.p_mm = (r.*pick).p_mm;
      const EvaluationSummary f = EvaluateTracks(rows, result->truth);
      j[std::string("rmse_") + name + "_mm"] = f.rmse_mm;
      j[std::string("max_error_") + name + "_mm"] = f.max_error_mm;
    }
    j["rmse_mm"] = e.rmse_mm;
    j["max_error_mm"] = e.max_error_mm;
    j["id_switches"] = e.id_switches;
    j["coverage"] = e.coverage;
    j["false_rows"] = e.false_instances;
  }
}

}  // namespace

Result<TrackRunResult> RunTracking(const TrackRunOptions& options) {
  if (!options.out_dir.empty()) {
    if (Status s = ValidateOutputFormats(options.formats); !s.ok()) return s;
  }
  TrackRunResult result;
  TrackerOptions tracker_options = options.tracker;
  const bool bodies_from_scenario = options.bodies == "scenario";
  if (!options.bodies.empty() && !bodies_from_scenario) {
    auto defs = ReadBodiesYaml(options.bodies);
    if (!defs.ok()) return defs.status();
    tracker_options.main.bodies = *defs;
  }
  std::vector<double> camera_s, main_s;
  // The output files, opened once the source gives the frame rate and before the first
  // frame; the tracks go on disk as the run goes.
  std::unique_ptr<TrackFileWriter> out;
  std::unique_ptr<BodyFileWriter> body_out;  // with bodies: DIR/bodies.csv
  auto open_outputs = [&](double frame_rate) -> Status {
    if (options.out_dir.empty()) return Status::Ok();
    Result<std::unique_ptr<TrackFileWriter>> w =
        OpenRunOutputs(options.out_dir, options.formats, frame_rate, options.force);
    if (!w.ok()) return w.status();
    out = std::move(*w);
    if (!tracker_options.main.bodies.empty()) {
      Result<std::unique_ptr<BodyFileWriter>> b =
          BodyFileWriter::Open((fs::path(options.out_dir) / "bodies.csv").string());
      if (!b.ok()) return b.status();
      body_out = std::move(*b);
    }
    return Status::Ok();
  };
  int64_t next_flush = 0;
  double noise_sigma_px = 0;  // the tracker's, after the last frame set
  Status write_error;
  // Keeps one frame set's markers and stage times (every source does the same).
  auto record = [&](const Tracker& tracker, int64_t frame, double t,
                    const std::vector<Marker3d>& markers) {
    camera_s.push_back(tracker.last_times().camera_s);
    main_s.push_back(tracker.last_times().main_s);
    noise_sigma_px = tracker.noise_sigma_px();
    const size_t before = result.tracks.size();
    AppendTrackRows(frame, t, markers, &result.tracks);
    const size_t bodies_before = result.bodies.size();
    AppendBodyRows(frame, t, tracker.last_bodies(), &result.bodies);
    if (!out) return true;
    out->Append({result.tracks.begin() + static_cast<std::ptrdiff_t>(before), result.tracks.end()});
    if (body_out) {
      body_out->Append({result.bodies.begin() + static_cast<std::ptrdiff_t>(bodies_before),
                        result.bodies.end()});
    }
    if (MonotonicNs() >= next_flush) {
      write_error = out->Flush();
      if (body_out && write_error.ok()) write_error = body_out->Flush();
      next_flush = MonotonicNs() + kTrackFlushIntervalNs;
    }
    return write_error.ok();
  };
  // A run that fails (a write, a source, a file read after the frames) leaves none of
  // its outputs.
  bool finished = false;
  struct RemoveUnlessFinished {
    std::unique_ptr<TrackFileWriter>& writer;
    std::unique_ptr<BodyFileWriter>& body_writer;
    const bool& finished;
    ~RemoveUnlessFinished() {
      if (body_writer && !finished) body_writer->Remove();
      if (writer && !finished) writer->Remove();
    }
  } cleanup{out, body_out, finished};
  auto fail_write = [&]() -> Status { return write_error; };
  Stopwatch wall;
  double fps = 30;

  if (StartsWith(options.source, "sim:")) {
    auto scenario = LoadScenario(options.source.substr(4));
    if (!scenario.ok()) return scenario.status();
    if (options.fps > 0) scenario->fps = options.fps;
    if (scenario->IsBoard()) {
      return Status::InvalidArgument(options.source + ": a board scenario has no markers to track");
    }
    fps = scenario->fps;
    if (bodies_from_scenario) {
      auto defs = ScenarioBodyDefinitions(*scenario);
      if (!defs.ok()) return defs.status();
      tracker_options.main.bodies = *defs;
    }
    if (options.sphere_radius_mm >= 0) {
      tracker_options.camera.sphere_radius_mm = options.sphere_radius_mm;
    } else if (!scenario->bodies.empty()) {
      tracker_options.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
    } else if (scenario->replay) {
      tracker_options.camera.sphere_radius_mm = scenario->replay_radius_mm;
    }
    if (std::string e = tracker_options.Validate(); !e.empty()) return Status::InvalidArgument(e);
    auto shared = std::make_shared<const Scenario>(std::move(*scenario));
    std::unique_ptr<SimSource> source;  // scenarios of images
    if (!shared->SimulatesDetections()) {
      auto created = SimSource::Create(shared, {}, options.seed);
      if (!created.ok()) return created.status();
      source = std::move(*created);
    }
    int64_t frames = shared->NumFrames();
    if (options.max_frames >= 0) frames = std::min(frames, options.max_frames);
    // The simulator renders through its own (true) rig; --rig reconstructs with another,
    // e.g. a calibrated one: the truth is in the simulator's world, so that rig must have
    // been put in it (`ocelli calibrate world`).
    Rig tracker_rig = shared->rig;
    if (!options.rig_path.empty()) {
      auto rig = ReadRig(options.rig_path);
      if (!rig.ok()) return rig.status();
      for (const Camera& cam : shared->rig.cameras) {
        if (!rig->Find(cam.camera_id)) {
          return Status::InvalidArgument(options.rig_path + " has no camera " +
                                         std::to_string(cam.camera_id.value) + " of " +
                                         options.source);
        }
      }
      tracker_rig.cameras.clear();
      for (const Camera& cam : shared->rig.cameras)
        tracker_rig.cameras.push_back(*rig->Find(cam.camera_id));
    }
    if (Status s = open_outputs(fps); !s.ok()) return s;
    Tracker tracker(tracker_rig, tracker_options);
    for (int64_t k = 0; k < frames; ++k) {
      if (!source) {
        std::vector<std::pair<CameraId, std::vector<Detection>>> dets;
        for (size_t c = 0; c < shared->rig.cameras.size(); ++c) {
          dets.emplace_back(shared->rig.cameras[c].camera_id,
                            shared->SimulateDetections(int(k), int(c), options.seed));
        }
        const double t = shared->FrameTime(int(k));
        const std::vector<Marker3d> markers = tracker.ProcessDetections(dets, k, t);
        if (!record(tracker, k, t, markers)) return fail_write();
        continue;
      }
      const std::vector<CapturedFrame> captured = source->Capture(k);
      const double t = captured.empty() ? shared->FrameTime(int(k)) : captured[0].time_s;
      const std::vector<Marker3d> markers = tracker.ProcessFrames(captured, k, t);
      if (!record(tracker, k, t, markers)) return fail_write();
    }
    result.truth = ScenarioTruth(*shared, frames);
    result.bodies_truth = ScenarioBodyTruth(*shared, frames);
  } else if (IsRecordedSourceSpec(options.source)) {
    // Recorded frames: image folders (dir:) or one video per camera (video:), with the
    // rig in the folder unless --rig names it.
    auto recorded = OpenRecordedSource(options.source, options.fps);
    if (!recorded.ok()) return recorded.status();
    const std::string dir = recorded->folder;
    const std::string rig_path =
        options.rig_path.empty() ? (fs::path(dir) / "rig.yaml").string() : options.rig_path;
    auto rig = ReadRig(rig_path);
    if (!rig.ok()) return rig.status();
    if (options.sphere_radius_mm >= 0) {
      tracker_options.camera.sphere_radius_mm = options.sphere_radius_mm;
    }
    if (std::string e = tracker_options.Validate(); !e.empty()) return Status::InvalidArgument(e);
    fps = recorded->fps;
    std::unique_ptr<FrameSource>& source = recorded->source;
    int64_t frames = source->num_frames();
    if (options.max_frames >= 0) frames = std::min(frames, options.max_frames);
    if (Status s = open_outputs(fps); !s.ok()) return s;
    Tracker tracker(*rig, tracker_options);
    int64_t bad_frames = 0, good_images = 0;
    for (int64_t k = 0; k < frames; ++k) {
      std::vector<CapturedFrame> captured = source->Capture(k);
      for (CapturedFrame& f : captured) {
        // An image of another size or kind than the rig's camera is reported like an
        // unreadable one (the camera stage takes only the rig's size).
        if (f.status.ok() && !f.image.empty()) {
          const Camera* cam = rig->Find(f.camera_id);
          if (cam == nullptr) {
            f.status = Status::InvalidArgument("camera " + std::to_string(f.camera_id.value) +
                                               " of " + dir + " is not in the rig " + rig_path);
          } else if (f.image.type() != CV_8UC1 || f.image.cols != cam->width ||
                     f.image.rows != cam->height) {
            f.status = Status::InvalidArgument(
                options.source + ": camera " + std::to_string(f.camera_id.value) + " frame " +
                std::to_string(k) + ": image " + std::to_string(f.image.cols) + "x" +
                std::to_string(f.image.rows) + ", the rig's camera is " +
                std::to_string(cam->width) + "x" + std::to_string(cam->height));
          }
          if (!f.status.ok()) f.image.release();
        }
        if (f.status.ok() && !f.image.empty()) ++good_images;
        if (!f.status.ok()) {
          ++bad_frames;
          if (bad_frames <= 10)
            std::fprintf(stderr, "ocelli track: %s\n", f.status.message().c_str());
        }
      }
      const double t = captured.empty() ? k / fps : captured[0].time_s;
      const std::vector<Marker3d> markers = tracker.ProcessFrames(captured, k, t);
      if (!record(tracker, k, t, markers)) return fail_write();
    }
    const std::string truth = (fs::path(dir) / "truth.csv").string();
    if (fs::exists(truth)) {
      auto rows = ReadTruthCsv(truth);
      if (!rows.ok()) return rows.status();
      for (const TruthRow& r : *rows) {
        if (r.frame < frames) result.truth.push_back(r);
      }
    }
    result.summary["unreadable_images"] = bad_frames;
    if (frames > 0 && good_images == 0) {
      return Status::InvalidArgument(dir + ": none of the " + std::to_string(bad_frames) +
                                     " images could be used (see the messages above)");
    }
  } else if (StartsWith(options.source, "detections:")) {
    if (options.rig_path.empty()) {
      return Status::InvalidArgument("a detections: source needs --rig RIG.yaml");
    }
    auto rig = ReadRig(options.rig_path);
    if (!rig.ok()) return rig.status();
    if (options.sphere_radius_mm >= 0) {
      tracker_options.camera.sphere_radius_mm = options.sphere_radius_mm;
    }
    if (std::string e = tracker_options.Validate(); !e.empty()) return Status::InvalidArgument(e);
    const std::string path = options.source.substr(11);
    auto rows = ReadDetectionsCsv(path);
    if (!rows.ok()) return rows.status();
    if (options.fps > 0) fps = options.fps;
    std::map<int64_t, std::map<int64_t, std::vector<Detection>>> by_frame;
    for (const DetectionRow& r : *rows) {
      // A camera the rig does not have would be dropped without a word.
      if (rig->Find(CameraId(r.camera)) == nullptr) {
        return Status::InvalidArgument(path + ": frame " + std::to_string(r.frame) + ": camera " +
                                       std::to_string(r.camera) + " is not in the rig " +
                                       options.rig_path);
      }
      Detection d;
      d.uv_px = Eigen::Vector2d(r.u_px, r.v_px);
      d.radius_px = r.radius_px;
      d.score = r.score;
      std::vector<Detection>& image = by_frame[r.frame][r.camera];
      if (image.size() >= static_cast<size_t>(kMaxDetectionsPerImage)) {
        return Status::InvalidArgument(
            path + ": frame " + std::to_string(r.frame) + " camera " + std::to_string(r.camera) +
            ": more than " + std::to_string(kMaxDetectionsPerImage) + " detections in one image");
      }
      image.push_back(d);
    }
    // The same detection twice would be two spheres at one place: a ghost marker.
    for (auto& [frame, cameras] : by_frame) {
      for (auto& [camera, dets] : cameras) {
        std::vector<std::pair<double, double>> uv;
        for (const Detection& d : dets) uv.emplace_back(d.uv_px.x(), d.uv_px.y());
        std::sort(uv.begin(), uv.end());
        if (std::adjacent_find(uv.begin(), uv.end()) != uv.end()) {
          return Status::InvalidArgument(path + ": frame " + std::to_string(frame) + " camera " +
                                         std::to_string(camera) +
                                         ": the same detection given twice");
        }
      }
    }
    if (Status s = open_outputs(fps); !s.ok()) return s;
    Tracker tracker(*rig, tracker_options);
    const int64_t last = by_frame.empty() ? -1 : by_frame.rbegin()->first;
    int64_t frames = last + 1;
    if (options.max_frames >= 0) frames = std::min(frames, options.max_frames);
    for (int64_t k = 0; k < frames; ++k) {
      std::vector<std::pair<CameraId, std::vector<Detection>>> dets;
      for (const Camera& cam : rig->cameras) {
        auto it = by_frame.find(k);
        std::vector<Detection> v;
        if (it != by_frame.end()) {
          auto jt = it->second.find(cam.camera_id.value);
          if (jt != it->second.end()) v = jt->second;
        }
        dets.emplace_back(cam.camera_id, std::move(v));
      }
      const double t = k / fps;
      const std::vector<Marker3d> markers = tracker.ProcessDetections(dets, k, t);
      if (!record(tracker, k, t, markers)) return fail_write();
    }
  } else {
    if (bodies_from_scenario)
      return Status::InvalidArgument("--bodies scenario needs a sim: source");
    return Status::InvalidArgument(
        "unknown source '" + options.source +
        "' (sim:builtin:NAME, sim:FILE, dir:DIR, video:DIR, detections:FILE.csv)");
  }
  SmoothTrackRows(tracker_options.main.tracker.motion, &result.tracks);
  Summarise(camera_s, main_s, wall.ElapsedSeconds(), &result);
  result.summary["source"] = options.source;
  result.summary["noise_sigma_px"] = noise_sigma_px;
  if (!tracker_options.main.bodies.empty()) {
    nlohmann::json& b = result.summary["bodies"];
    b["defined"] = tracker_options.main.bodies.size();
    b["rows"] = result.bodies.size();
    if (!result.bodies_truth.empty()) {
      const BodyEvaluation e = EvaluateBodies(result.bodies, result.bodies_truth);
      b["truth_rows"] = e.truth_rows;
      b["measured_rows"] = e.measured_rows;
      b["predicted_rows"] = e.predicted_rows;
      b["coverage"] = e.coverage;
      b["position_rmse_mm"] = e.position_rmse_mm;
      b["position_max_mm"] = e.position_max_mm;
      b["orientation_rmse_deg"] = e.orientation_rmse_deg;
      b["orientation_max_deg"] = e.orientation_max_deg;
      b["swaps"] = e.swaps;
    }
  }
  if (out) {
    if (Status s =
            FinishRunOutputs(out.get(), options.out_dir, result.truth, false, &result.tracks);
        !s.ok())
      return s;
    if (body_out) {
      if (Status s = body_out->Close(); !s.ok()) return s;
    }
    if (!result.bodies_truth.empty()) {
      const std::string path = (fs::path(options.out_dir) / "bodies_truth.csv").string();
      if (Status s = WriteBodiesCsv(path, result.bodies_truth); !s.ok()) {
        out->Remove();
        return s;
      }
    }
  }
  finished = true;
  return result;
}

}  // namespace ocelli
