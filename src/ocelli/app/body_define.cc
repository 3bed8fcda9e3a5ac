#include "ocelli/app/body_define.h"

#include <algorithm>
#include <filesystem>
#include <map>

#include "ocelli/app/run_outputs.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {

Result<BodyDefinition> BodyFromTracks(const std::string& tracks_csv, int64_t frame,
                                      const std::vector<int64_t>& markers, const std::string& name,
                                      double tolerance_mm) {
  auto rows = ReadTracksCsv(tracks_csv);
  if (!rows.ok()) return rows.status();
  std::map<int64_t, Eigen::Vector3d> in_frame;
  for (const TrackRow& r : *rows) {
    if (r.frame == frame) in_frame[r.id] = r.p_mm;
  }
  if (in_frame.empty())
    return Status::InvalidArgument(tracks_csv + ": no markers in frame " + std::to_string(frame));
  BodyDefinition def;
  def.name = name;
  def.tolerance_mm = tolerance_mm;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int64_t id : markers) {
    auto it = in_frame.find(id);
    if (it == in_frame.end()) {
      std::string have;
      for (const auto& [k, p] : in_frame) have += (have.empty() ? "" : ",") + std::to_string(k);
      return Status::InvalidArgument(tracks_csv + ": frame " + std::to_string(frame) +
                                     " has no marker " + std::to_string(id) + " (it has " + have +
                                     ")");
    }
    def.markers_mm.push_back(it->second);
    centroid += it->second;
  }
  if (!markers.empty()) centroid /= static_cast<double>(markers.size());
  for (Eigen::Vector3d& p : def.markers_mm) p -= centroid;
  if (std::string e = CheckBodyDesign(def); !e.empty()) return Status::InvalidArgument(e);
  return def;
}

Result<std::vector<BodyDefinition>> DefineBodies(const BodyDefineOptions& options) {
  if (options.out.empty()) return Status::InvalidArgument("no output file (--out bodies.yaml)");
  std::vector<BodyDefinition> add;
  if (!options.from_scenario.empty()) {
    auto scenario = LoadScenario(options.from_scenario);
    if (!scenario.ok()) return scenario.status();
    auto defs = ScenarioBodyDefinitions(*scenario, options.tolerance_mm);
    if (!defs.ok()) return defs.status();
    add = *defs;
  } else {
    if (options.from_tracks.empty())
      return Status::InvalidArgument("give --from tracks.csv or --from-scenario SPEC");
    if (options.name.empty()) return Status::InvalidArgument("the body needs a --name");
    auto def = BodyFromTracks(options.from_tracks, options.frame, options.markers, options.name,
                              options.tolerance_mm);
    if (!def.ok()) return def.status();
    add.push_back(*def);
  }
  std::vector<BodyDefinition> bodies;
  std::error_code ec;
  if (std::filesystem::exists(options.out, ec)) {
    auto existing = ReadBodiesYaml(options.out);
    if (!existing.ok()) return existing.status();
    bodies = *existing;
  }
  for (const BodyDefinition& b : add) {
    auto it = std::find_if(bodies.begin(), bodies.end(),
                           [&](const BodyDefinition& o) { return o.name == b.name; });
    if (it != bodies.end()) {
      if (!options.replace)
        return Status::InvalidArgument(options.out + ": already has a body '" + b.name +
                                       "' (--replace replaces it)");
      *it = b;
    } else {
      bodies.push_back(b);
    }
  }
  if (std::string e = CheckBodySet(bodies); !e.empty())
    return Status::InvalidArgument(options.out + ": " + e);
  if (Status s = WriteBodiesYaml(options.out, bodies); !s.ok()) return s;
  return bodies;
}

}  // namespace ocelli
