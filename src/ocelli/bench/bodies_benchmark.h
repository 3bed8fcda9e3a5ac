// Measurements behind `ocelli bench bodies`: rigid-body identification + pose per frame
// set (bodies/body_tracker.h) for N bodies of M markers among L loose markers on the
// papers' rig, each point seen by all four cameras. Rows:
//   tracked        the steady state: ids of the last frame set as the prior, Kabsch +
//                  Gauss-Newton on the 2-D observations (what a live run does);
//   tracked_3d     the same, pose from the 3-D points only (Kabsch, no 2-D refinement);
//   search         no prior (a new tracker per frame set): every body found by the
//                  distance-pattern search, then posed as in `tracked`;
//   kabsch_only    the same-run baseline: Eigen::umeyama on the known correspondences
//                  of every body, nothing else.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ocelli {

struct BodiesBenchOptions {
  int bodies = 10;
  int markers_per_body = 5;
  int loose_markers = 100;
  int frame_sets = 64;  // distinct frame sets cycled through while timing
  double seconds_per_row = 0.5;
  uint64_t seed = 1;
};

struct BodiesBenchRow {
  std::string method;
  double mean_us = 0;  // wall time per frame set
  double p50_us = 0;   // the median: what a frame set takes when nothing preempts it
  double p99_us = 0;
  int64_t frame_sets = 0;
  double found_fraction = 0;  // bodies found / bodies, over the timed frame sets
  double position_rmse_mm = 0;
};

struct BodiesBenchResult {
  std::vector<BodiesBenchRow> rows;
};

BodiesBenchResult RunBodiesBench(const BodiesBenchOptions& options);

}  // namespace ocelli
