// Scores tracked 3-D markers against ground truth (truth.csv): per frame, truth markers
// and tracks are matched one-to-one by distance (closest pairs first, within a gate);
// an ID switch is a truth marker whose matched track id differs from the one it last had.
#pragma once

#include <cstdint>
#include <vector>

#include "ocelli/io/csv_tables.h"

namespace ocelli {

struct EvaluationOptions {
  double gate_mm = 20.0;  // a track farther than this from a truth marker is not a match
};

struct EvaluationSummary {
  int64_t frames = 0;           // frames with truth
  int64_t truth_instances = 0;  // (frame, truth marker) pairs
  int64_t matched_instances = 0;
  int64_t false_instances = 0;  // track rows matched to no truth marker
  double coverage = 0;          // matched / truth instances
  double rmse_mm = 0;
  double max_error_mm = 0;
  int64_t id_switches = 0;
  int64_t distinct_track_ids = 0;
};

EvaluationSummary EvaluateTracks(const std::vector<TrackRow>& tracks,
                                 const std::vector<TruthRow>& truth,
                                 const EvaluationOptions& options = {});

}  // namespace ocelli
