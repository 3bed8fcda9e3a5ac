// What a tracking run leaves in its output folder, the same for `ocelli track` and the
// cluster's main: tracks in each asked format (tracks.csv, tracks.trc, tracks.c3d) and,
// for simulated runs, the truth beside them (truth.csv); docs/recordings.md.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/status.h"

namespace ocelli {

// Checked before a run starts, so a typo is not found only after the whole run.
Status ValidateOutputFormats(const std::vector<std::string>& formats);

// The simulator's truth of frames [0, frames).
std::vector<TruthRow> ScenarioTruth(const Scenario& scenario, int64_t frames);

// Writes the tracks in every format (each file atomically) and truth.csv if `truth` is
// not empty. `fps`: the frame rate written into TRC and C3D headers.
Status WriteRunOutputs(const std::string& out_dir, const std::vector<std::string>& formats,
                       const std::vector<TrackRow>& tracks, const std::vector<TruthRow>& truth,
                       double fps);

}  // namespace ocelli
