// Scores tracked 3-D markers against ground truth (truth.csv): per frame, truth markers
// and tracks are matched one-to-one by distance (closest pairs first, within a gate that
// widens with a track's own standard deviation);
// an ID switch is a truth marker whose matched track id differs from the one it last had.
#pragma once

#include <cstdint>
#include <vector>

#include "ocelli/io/csv_tables.h"

namespace ocelli {

struct EvaluationOptions {
  // A track farther than this from a truth marker is not a match ...
  double gate_mm = 20.0;
  // ... unless it is within this many of its own standard deviations of the distance
  // (sqrt of the covariance's trace, sqrt(3) sd_mm): a far scene's points scatter by
  // centimetres and are still the marker.
  double gate_sigmas = 6.0;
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

// Rigid bodies (bodies.csv) against their truth (bodies_truth.csv), matched by frame and
// body name. Predicted rows (n_markers = 0) are counted apart and not in the errors. A
// swap is a measured row nearer (in position) to another body's truth of that frame than
// to its own.
struct BodyEvaluation {
  int64_t truth_rows = 0;
  int64_t measured_rows = 0;   // found (n_markers > 0) and matched to a truth row
  int64_t predicted_rows = 0;  // n_markers = 0
  double coverage = 0;         // measured / truth rows
  double position_rmse_mm = 0;
  double position_max_mm = 0;
  double orientation_rmse_deg = 0;
  double orientation_max_deg = 0;
  int64_t swaps = 0;
};

BodyEvaluation EvaluateBodies(const std::vector<BodyRow>& bodies,
                              const std::vector<BodyRow>& truth);

}  // namespace ocelli
