#include "ocelli/bench/track_benchmark.h"

#include <algorithm>
#include <string>

#include "ocelli/app/run_tracking.h"
#include "ocelli/bench/reconstruct_benchmark.h"
#include "ocelli/capture/sim_source.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/process.h"
#include "ocelli/util/stats.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {
constexpr double kMiB = 1024.0 * 1024.0;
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
  Tracker tracker(scenario->rig, options);
  std::vector<double> latency_ms, camera_ms, main_ms;
  double rss_mid = 0;
  Stopwatch total;
  for (int k = 0; k < frames; ++k) {
    Stopwatch one;
    const std::vector<Marker3d> markers =
        tracker.ProcessFrames(rendered[k], k, rendered[k][0].time_s);
    latency_ms.push_back(one.ElapsedSeconds() * 1e3);
    camera_ms.push_back(tracker.last_times().camera_s * 1e3);
    main_ms.push_back(tracker.last_times().main_s * 1e3);
    if (k == frames / 2) rss_mid = MemoryOf().rss_bytes / kMiB;
  }
  const double total_s = total.ElapsedSeconds();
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
  std::vector<double> sorted = latency_ms;
  std::sort(sorted.begin(), sorted.end());
  nlohmann::json out;
  out["scenario"] = "paper-helix-z-3 (4 cameras 640x480, 3 spheres), pre-rendered";
  out["frames"] = frames;
  out["framesets_per_s"] = frames / total_s;
  out["camera_stage_ms_mean"] = mean(camera_ms);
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
    Tracker t2(scenario->rig, two);
    std::vector<double> lat;
    Stopwatch all;
    for (int k = 0; k < frames; ++k) {
      Stopwatch one;
      t2.ProcessFrames(rendered[k], k, rendered[k][0].time_s);
      lat.push_back(one.ElapsedSeconds() * 1e3);
    }
    const double fps2 = frames / all.ElapsedSeconds();
    std::sort(lat.begin(), lat.end());
    out["framesets_per_s_2_threads"] = fps2;
    out["latency_p99_ms_2_threads"] = Percentile(lat, 0.99);
    out["two_thread_speedup"] = fps2 / out["framesets_per_s"].get<double>();
  }
  out["reconstruction_100x16"] = BenchmarkReconstruction(ctx.quick ? 10 : 100, ctx.quick ? 4 : 16,
                                                         ctx.quick ? 10 : 200, ctx.seed);
  return out;
}

}  // namespace ocelli
