// What a tracking run leaves in its output folder, the same for `ocelli track` and the
// cluster's main: tracks in each asked format (tracks.csv, tracks.trc, tracks.c3d),
// written as the run goes (io/track_files.h) and, for simulated runs, the truth beside
// them (truth.csv) at the end; docs/recordings.md.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ocelli/bodies/body_definition.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/io/track_files.h"
#include "ocelli/scene/body_pose.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/status.h"

namespace ocelli {

// Checked before a run starts, so a typo is not found only after the whole run.
Status ValidateOutputFormats(const std::vector<std::string>& formats);

// The simulator's truth of frames [0, frames).
std::vector<TruthRow> ScenarioTruth(const Scenario& scenario, int64_t frames);
// The true poses of the scenario's named bodies in frames [0, frames) (bodies_truth.csv;
// n_markers: the spheres present, rmse_mm 0).
std::vector<BodyRow> ScenarioBodyTruth(const Scenario& scenario, int64_t frames);
// The definitions of the scenario's named bodies (their spheres' offsets), checked by
// CheckBodySet; InvalidArgument if it has none or they are refused.
Result<std::vector<BodyDefinition>> ScenarioBodyDefinitions(const Scenario& scenario,
                                                            double tolerance_mm = 0.5);
// BodyPose -> bodies.csv rows.
void AppendBodyRows(int64_t frame, double time_s, const std::vector<BodyPose>& bodies,
                    std::vector<BodyRow>* rows);

// How often a run puts its tracks on disk: a crash loses at most this much.
constexpr int64_t kTrackFlushIntervalNs = 200'000'000;

// Before any work: the formats, the folder (created; it must be writable), and no
// earlier run's outputs in it unless `force` (they would be overwritten, or mixed into
// this run's by whoever reads the folder).
Result<std::unique_ptr<TrackFileWriter>> OpenRunOutputs(const std::string& out_dir,
                                                        const std::vector<std::string>& formats,
                                                        double fps, bool force);
// Closes the track files and writes truth.csv if `truth` is not empty. `keep_on_error`:
// a live recording keeps what reached the disk when a write fails (the error says up to
// which frame); otherwise every output of the run is removed.
// `final_rows`: the run's rows with the smoothed estimates (TrackFileWriter::Close).
Status FinishRunOutputs(TrackFileWriter* writer, const std::string& out_dir,
                        const std::vector<TruthRow>& truth, bool keep_on_error,
                        const std::vector<TrackRow>* final_rows = nullptr);

}  // namespace ocelli
