#include "ocelli/app/run_outputs.h"

#include <unistd.h>

#include <filesystem>

#include "ocelli/util/input_file.h"

namespace ocelli {

namespace fs = std::filesystem;

Status ValidateOutputFormats(const std::vector<std::string>& formats) {
  if (formats.empty()) return Status::InvalidArgument("no output format given (csv, trc, c3d)");
  for (const std::string& f : formats) {
    if (f != "csv" && f != "trc" && f != "c3d") {
      return Status::InvalidArgument("unknown output format '" + f + "' (csv, trc, c3d)");
    }
  }
  return Status::Ok();
}

std::vector<TruthRow> ScenarioTruth(const Scenario& scenario, int64_t frames) {
  std::vector<TruthRow> rows;
  for (int64_t k = 0; k < frames; ++k) {
    const SimFrame f = scenario.Frame(static_cast<int>(k));
    for (const SphereInstance& s : f.spheres) {
      rows.push_back({k, f.time_s, s.marker.value, s.center_in_world});
    }
  }
  return rows;
}

std::vector<BodyRow> ScenarioBodyTruth(const Scenario& scenario, int64_t frames) {
  std::vector<BodyRow> rows;
  for (int64_t k = 0; k < frames; ++k) {
    const double t = scenario.FrameTime(static_cast<int>(k));
    for (const SphereBody& b : scenario.bodies) {
      if (b.name.empty()) continue;
      const Rigid3d pose = b.WorldFromBodyAt(t);
      BodyRow r;
      r.frame = k;
      r.time_s = t;
      r.body = b.name;
      r.p_mm = pose.translation;
      const Eigen::Quaterniond q = pose.rotation.normalized();
      r.q_wxyz = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
      if (r.q_wxyz[0] < 0) r.q_wxyz = -r.q_wxyz;
      r.n_markers = static_cast<int>(b.offsets_mm.size()) - (b.HiddenMarkerAt(t) >= 0 ? 1 : 0);
      rows.push_back(r);
    }
  }
  return rows;
}

Result<std::vector<BodyDefinition>> ScenarioBodyDefinitions(const Scenario& scenario,
                                                            double tolerance_mm) {
  std::vector<BodyDefinition> defs;
  for (const SphereBody& b : scenario.bodies) {
    if (b.name.empty()) continue;
    defs.push_back({b.name, b.offsets_mm, tolerance_mm});
  }
  if (defs.empty())
    return Status::InvalidArgument(scenario.name + ": the scenario has no named bodies");
  if (std::string e = CheckBodySet(defs); !e.empty())
    return Status::InvalidArgument(scenario.name + ": " + e);
  return defs;
}

void AppendBodyRows(int64_t frame, double time_s, const std::vector<BodyPose>& bodies,
                    std::vector<BodyRow>* rows) {
  for (const BodyPose& p : bodies) {
    BodyRow r;
    r.frame = frame;
    r.time_s = time_s;
    r.body = p.name;
    r.p_mm = p.world_from_body_translation;
    const Eigen::Quaterniond q = p.world_from_body_rotation.normalized();
    r.q_wxyz = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    if (r.q_wxyz[0] < 0) r.q_wxyz = -r.q_wxyz;  // one of the two signs: w >= 0
    r.rmse_mm = p.rmse_mm;
    r.n_markers = p.predicted ? 0 : p.n_markers;
    rows->push_back(r);
  }
}

Result<std::unique_ptr<TrackFileWriter>> OpenRunOutputs(const std::string& out_dir,
                                                        const std::vector<std::string>& formats,
                                                        double fps, bool force) {
  if (Status s = ValidateOutputFormats(formats); !s.ok()) return s;
  std::error_code ec;
  if (Status s = CheckOutputFolder(out_dir); !s.ok()) return s;
  if (!force) {
    for (const char* name : {"tracks.csv", "tracks.trc", "tracks.c3d", "truth.csv", "bodies.csv",
                             "bodies_truth.csv"}) {
      if (fs::exists(fs::path(out_dir) / name, ec)) {
        return Status::InvalidArgument(out_dir + ": holds the outputs of an earlier run (" + name +
                                       "); choose another folder or give --force");
      }
    }
  }
  // A truth.csv of an earlier run would pass for this run's.
  if (force) {
    for (const char* name : {"truth.csv", "bodies.csv", "bodies_truth.csv"})
      fs::remove(fs::path(out_dir) / name, ec);
  }
  TrackFilesOptions o;
  o.dir = out_dir;
  o.formats = formats;
  o.frame_rate_hz = fps;
  return TrackFileWriter::Open(o);
}

Status FinishRunOutputs(TrackFileWriter* writer, const std::string& out_dir,
                        const std::vector<TruthRow>& truth, bool keep_on_error,
                        const std::vector<TrackRow>* final_rows) {
  Status s = writer->Close(final_rows);
  if (s.ok() && !truth.empty())
    s = WriteTruthCsv((fs::path(out_dir) / "truth.csv").string(), truth);
  if (!s.ok() && !keep_on_error) writer->Remove();
  return s;
}

}  // namespace ocelli
