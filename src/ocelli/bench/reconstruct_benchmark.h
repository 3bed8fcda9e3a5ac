// The reconstruction benchmark: association + reconstruction + 3-D tracking per frame
// set on synthetic observations (recon/synthetic.h), for the lead's `ocelli bench`.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace ocelli {

// `markers` markers on smooth random trajectories in front of `cameras` cameras on a
// ring (4 cameras: the papers' 640x480, f = 1190 px at 1.2 m; more: 2.5 m, f = 1000 px,
// a 0.8 m volume), 0.2 px noise, consistent 2-D track ids, `frames` frame sets at 60 Hz
// generated before timing. Runs MarkerTracker3d::Process with the fast and the paper's
// correspondence and reports, per form: framesets_per_s (steady state, first frame set
// excluded; framesets_per_s_at_p50 = 1 / median latency), latency_p50_us / latency_p99_us,
// first_frameset_us (cold start: every marker new), annotate / correspondence / reconstruction /
// track_update _mean_us (the steps, MarkerTracker3d::last_timing), markers_found_mean, id_switches
// and rmse_mm against the truth, allocations are not counted here (see marker_tracker_test). Fields
// named with units. The fast form's figures are the best of 3 runs with fresh trackers
// (the same tracking each run, the times the least disturbed).
nlohmann::json BenchmarkReconstruction(int markers, int cameras, int frames, uint64_t seed);

}  // namespace ocelli
