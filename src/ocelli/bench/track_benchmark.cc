#include "ocelli/bench/track_benchmark.h"

#include <algorithm>
#include <functional>
#include <string>

#include "ocelli/app/run_tracking.h"
#include "ocelli/bench/reconstruct_benchmark.h"
#include "ocelli/capture/sim_source.h"
#include "ocelli/detect/blob_detector.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/process.h"
#include "ocelli/util/stats.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {
constexpr double kMiB = 1024.0 * 1024.0;

// One fresh tracker over every frame set: the wall time and, per frame set, the latency
// and the two stages' times (ms). `at_half` runs once, halfway.
struct TrackerRun {
  double seconds = 0;
  std::vector<double> latency_ms, camera_ms, main_ms;
};
TrackerRun RunTracker(const Rig& rig, const TrackerOptions& options,
                      const std::vector<std::vector<CapturedFrame>>& rendered,
                      const std::function<void()>& at_half = {}) {
  const int frames = static_cast<int>(rendered.size());
  Tracker tracker(rig, options);
  TrackerRun run;
  run.latency_ms.reserve(frames);
  run.camera_ms.reserve(frames);
  run.main_ms.reserve(frames);
  Stopwatch total;
  for (int k = 0; k < frames; ++k) {
    Stopwatch one;
    tracker.ProcessFrames(rendered[k], k, rendered[k][0].time_s);
    run.latency_ms.push_back(one.ElapsedSeconds() * 1e3);
    run.camera_ms.push_back(tracker.last_times().camera_s * 1e3);
    run.main_ms.push_back(tracker.last_times().main_s * 1e3);
    if (k == frames / 2 && at_half) at_half();
  }
  run.seconds = total.ElapsedSeconds();
  return run;
}
}  // namespace

nlohmann::json RunTrackBenchmark(const TrackBenchmarkOptions& ctx) {
  auto scenario = LoadScenario("builtin:paper-helix-z-3");
  if (!scenario.ok()) return {{"error", scenario.status().message()}};
  const int frames = ctx.quick ? 30 : 600;
  // Pre-render: the rendering is not what is measured.
  Result<std::unique_ptr<SimSource>> source =
      SimSource::Create(std::make_shared<Scenario>(*scenario), {}, ctx.seed);
  if (!source.ok()) return {{"error", source.status().message()}};
  std::vector<std::vector<CapturedFrame>> rendered(frames);
  for (int k = 0; k < frames; ++k) rendered[k] = (*source)->Capture(k);
  const double rss_before = MemoryOf().rss_bytes / kMiB;

  TrackerOptions options;
  options.camera.sphere_radius_mm = scenario->bodies.front().radius_mm;
  // The detector alone on the same frames, with the options the camera stage gives it:
  // the baseline the camera stage (detection, centre correction, 2-D tracks) is held to.
  BlobDetectorOptions blob = options.camera.blob;
  blob.min_radius_px = options.camera.min_radius_px;
  blob.max_radius_px = options.camera.max_radius_px;
  BlobDetector detector(blob);
  std::vector<Detection> dets;

  // Rounds interleave the detector pass and a whole tracker run (a fresh tracker each,
  // the same frames); each figure is its best round, so a shared machine's load falls
  // on both alike. The latencies and stage times are those of the best tracker round.
  const int rounds = ctx.quick ? 1 : 3;
  double detector_best_s = 1e30;
  TrackerRun best{1e30};
  double rss_mid = 0;
  for (int round = 0; round < rounds; ++round) {
    Stopwatch pass;
    for (int k = 0; k < frames; ++k) {
      for (const CapturedFrame& f : rendered[k]) detector.Detect(f.image, &dets);
    }
    detector_best_s = std::min(detector_best_s, pass.ElapsedSeconds());
    TrackerRun run = RunTracker(scenario->rig, options, rendered, [&] {
      if (round == 0) rss_mid = MemoryOf().rss_bytes / kMiB;
    });
    if (run.seconds < best.seconds) best = std::move(run);
  }
  const double tracker_best_s = best.seconds;
  const std::vector<double>& latency_ms = best.latency_ms;
  const std::vector<double>& camera_ms = best.camera_ms;
  const std::vector<double>& main_ms = best.main_ms;
  double rss_after = 0, peak_after = 0;
  {
    const MemoryUsage m = MemoryOf();
    rss_after = m.rss_bytes / kMiB;
    peak_after = m.peak_rss_bytes / kMiB;
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / v.size();
  };
  const int cameras = static_cast<int>(rendered.front().size());
  const double detector_us = detector_best_s / (static_cast<double>(frames) * cameras) * 1e6;
  const double camera_stage_us = mean(camera_ms) * 1e3 / cameras;
  std::vector<double> sorted = latency_ms;
  std::sort(sorted.begin(), sorted.end());
  nlohmann::json out;
  out["scenario"] = "paper-helix-z-3 (4 cameras 640x480, 3 spheres), pre-rendered";
  out["frames"] = frames;
  out["rounds"] = rounds;
  out["framesets_per_s"] = frames / tracker_best_s;
  out["camera_stage_ms_mean"] = mean(camera_ms);
  out["camera_stage_us_per_frame"] = camera_stage_us;
  out["detector_us_per_frame"] = detector_us;
  out["camera_stage_to_detector"] = camera_stage_us / detector_us;
  out["main_stage_ms_mean"] = mean(main_ms);
  out["latency_p50_ms"] = Percentile(sorted, 0.5);
  out["latency_p99_ms"] = Percentile(sorted, 0.99);
  out["papers_framesets_per_s"] = 12.0;
  out["rss_before_tracker_mb"] = rss_before;
  out["rss_growth_mb"] = rss_after - rss_before;
  out["rss_growth_second_half_mb"] = rss_after - rss_mid;
  out["peak_rss_mb"] = peak_after;
  // Two threads for the camera stages (the cameras of a frame set split between them),
  // against the run above.
  {
    TrackerOptions two = options;
    two.camera_threads = 2;
    TrackerRun best2{1e30};
    for (int round = 0; round < rounds; ++round) {
      TrackerRun run = RunTracker(scenario->rig, two, rendered);
      if (run.seconds < best2.seconds) best2 = std::move(run);
    }
    const double best_s = best2.seconds;
    std::vector<double> best_lat = std::move(best2.latency_ms);
    const double fps2 = frames / best_s;
    std::sort(best_lat.begin(), best_lat.end());
    out["framesets_per_s_2_threads"] = fps2;
    out["latency_p99_ms_2_threads"] = Percentile(best_lat, 0.99);
    out["two_thread_speedup"] = fps2 / out["framesets_per_s"].get<double>();
  }
  out["reconstruction_100x16"] = BenchmarkReconstruction(ctx.quick ? 10 : 100, ctx.quick ? 4 : 16,
                                                         ctx.quick ? 10 : 200, ctx.seed);
  return out;
}

}  // namespace ocelli
