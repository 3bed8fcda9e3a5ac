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

Result<std::unique_ptr<TrackFileWriter>> OpenRunOutputs(const std::string& out_dir,
                                                        const std::vector<std::string>& formats,
                                                        double fps, bool force) {
  if (Status s = ValidateOutputFormats(formats); !s.ok()) return s;
  std::error_code ec;
  if (Status s = CheckOutputFolder(out_dir); !s.ok()) return s;
  if (!force) {
    for (const char* name : {"tracks.csv", "tracks.trc", "tracks.c3d", "truth.csv"}) {
      if (fs::exists(fs::path(out_dir) / name, ec)) {
        return Status::InvalidArgument(out_dir + ": holds the outputs of an earlier run (" + name +
                                       "); choose another folder or give --force");
      }
    }
  }
  // A truth.csv of an earlier run would pass for this run's.
  if (force) fs::remove(fs::path(out_dir) / "truth.csv", ec);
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
