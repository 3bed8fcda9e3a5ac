#include "ocelli/app/run_outputs.h"

#include <filesystem>

#include "ocelli/io/c3d.h"
#include "ocelli/io/trc_writer.h"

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

Status WriteRunOutputs(const std::string& out_dir, const std::vector<std::string>& formats,
                       const std::vector<TrackRow>& tracks, const std::vector<TruthRow>& truth,
                       double fps) {
  if (Status s = ValidateOutputFormats(formats); !s.ok()) return s;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return Status::IoError(out_dir + ": cannot create folder: " + ec.message());
  const fs::path dir(out_dir);
  for (const std::string& f : formats) {
    Status s;
    if (f == "csv") {
      s = WriteTracksCsv((dir / "tracks.csv").string(), tracks);
    } else if (f == "trc") {
      s = WriteTrc((dir / "tracks.trc").string(), tracks, fps);
    } else {
      s = WriteC3d((dir / "tracks.c3d").string(), tracks, fps);
    }
    if (!s.ok()) return s;
  }
  if (!truth.empty()) return WriteTruthCsv((dir / "truth.csv").string(), truth);
  return Status::Ok();
}

}  // namespace ocelli
