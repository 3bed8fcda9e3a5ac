// `ocelli track`: runs the single-process tracker over a source and writes the tracks.
//
// Sources:
//   sim:builtin:NAME | sim:FILE   render a scenario on the fly (truth.csv written too)
//   dir:DIR                       DIR/cam<k>/<frame>.png, rig DIR/rig.yaml unless --rig,
//                                 truth DIR/truth.csv when present
//   detections:FILE.csv           2-D detections (ocelli detect format, or any detector's),
//                                 rig from --rig
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ocelli/io/csv_tables.h"
#include "ocelli/pipeline/tracker.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct TrackRunOptions {
  std::string source;
  std::string rig_path;                        // required for detections:, optional for dir:
  int64_t max_frames = -1;                     // < 0: all
  std::string out_dir;                         // empty: write nothing
  bool force = false;                          // overwrite an earlier run's outputs in out_dir
  std::vector<std::string> formats = {"csv"};  // csv, trc, c3d
  uint64_t seed = 1;                           // simulator noise seed
  double fps = 0;                              // > 0 overrides the scenario's frame rate
  // < 0: the scenario's sphere radius for sim sources, else the tracker options' value.
  double sphere_radius_mm = -1;
  // Rigid bodies to track (docs/bodies.md): a bodies.yaml, or "scenario" for a sim
  // source's named bodies; empty: none (or tracker.main.bodies as given). With bodies,
  // DIR/bodies.csv is written as the run goes.
  std::string bodies;
  TrackerOptions tracker;
};

struct TrackRunResult {
  std::vector<TrackRow> tracks;
  std::vector<TruthRow> truth;        // empty when the source has none
  std::vector<BodyRow> bodies;        // bodies.csv's rows
  std::vector<BodyRow> bodies_truth;  // sim sources with named bodies: bodies_truth.csv
  nlohmann::json summary;             // the JSON `ocelli track --json` prints
};

Result<TrackRunResult> RunTracking(const TrackRunOptions& options);

// Marker3d -> tracks.csv rows (predicted markers are not written): the raw point, its
// sd, and the tracker's causal (filtered) estimate.
void AppendTrackRows(int64_t frame, double time_s, const std::vector<Marker3d>& markers,
                     std::vector<TrackRow>* rows);

// Fills the smoothed estimate of every row: per track id, the raw points (with their
// variances) through the filter of `motion` and the Rauch-Tung-Striebel smoother
// (track/rts_smoother.h). Rows keep their order.
void SmoothTrackRows(const ConstantAccelerationOptions& motion, std::vector<TrackRow>* rows);

}  // namespace ocelli
