// MainStats on a fake clock: percentiles against a sorted copy, the latency ring keeps
// the newest kLatencyWindow, frames per second over the last kFpsWindowNs, counters.
#include "ocelli/cluster/main_stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace ocelli {
namespace {

TEST(MainStats, PercentileIsTheNearestRankOfTheSortedValues) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.1, 80.0);
  for (size_t n : {1u, 2u, 3u, 10u, 999u, 1000u}) {
    std::vector<double> v(n);
    for (double& x : v) x = u(rng);
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    for (double p : {0.0, 0.01, 0.25, 0.5, 0.9, 0.99, 1.0}) {
      const size_t rank = static_cast<size_t>(std::lround(p * (n - 1)));
      // A selection, not an interpolation: the very element.
      EXPECT_EQ(Percentile(v, p), sorted[rank]) << "n " << n << " p " << p;
    }
  }
  EXPECT_EQ(Percentile({}, 0.5), 0.0);
}

TEST(MainStats, LatencyWindowKeepsTheNewestFrameSets) {
  MainStats stats;
  constexpr int64_t kMs = 1'000'000;
  const int64_t wall = 1'700'000'000'000'000'000;
  const int n = static_cast<int>(kLatencyWindow) + 500;
  // Frame set i took i ms from its last node send to the output.
  for (int i = 1; i <= n; ++i) stats.RecordOutput(wall + i * kMs, i * kMs, wall);
  stats.RecordOutput(wall, n * kMs, 0);  // no send time: counted, no latency
  const MainStatus s = stats.Snapshot();
  EXPECT_EQ(s.frame_sets_processed, static_cast<uint64_t>(n) + 1);
  EXPECT_EQ(s.last_output_wall_ns, wall);
  // The window holds 501..1500 ms: p50 is rank round(0.5 * 999) = 500 -> 1001 ms,
  // p99 rank round(0.99 * 999) = 989 -> 1490 ms. 1e-9 ms: the ns -> ms conversion.
  EXPECT_NEAR(s.latency_p50_ms, 1001.0, 1e-9);
  EXPECT_NEAR(s.latency_p99_ms, 1490.0, 1e-9);
  EXPECT_NEAR(stats.LatencyPercentileMs(0.0), 501.0, 1e-9);
}

TEST(MainStats, FramesPerSecondCountsTheLastSecondBeforeTheNewestOutput) {
  MainStats stats;
  constexpr int64_t kStepNs = 10'000'000;  // 100 Hz for 3 s
  for (int i = 0; i <= 300; ++i) stats.RecordOutput(i, i * kStepNs, 0);
  // Outputs within [t - 1 s, t]: 101 of them, both ends included.
  EXPECT_EQ(stats.Snapshot().fps, 101.0);
  EXPECT_EQ(stats.Snapshot().latency_p50_ms, 0.0);  // none had a send time
}

TEST(MainStats, Counters) {
  MainStats stats;
  stats.CountTrigger(111, 1);
  stats.CountTrigger(222, 2);
  EXPECT_EQ(stats.CountReject("bad"), 1u);
  EXPECT_EQ(stats.CountReject("worse"), 2u);
  stats.CountUnknownPeer();
  stats.CountRefusedRegistration();
  stats.CountRefusedRegistration();
  stats.CountProcessDrop();
  stats.SetRefusedKeys(3);
  stats.SetEndpoints({"tcp://127.0.0.1:1"});
  stats.SetRunning(true);
  const MainStatus s = stats.Snapshot();
  EXPECT_EQ(s.triggers_sent, 2);
  EXPECT_EQ(s.first_trigger_wall_ns, 111);
  EXPECT_EQ(s.next_sequence, 2);
  EXPECT_EQ(s.rejected, 2u);
  EXPECT_EQ(s.last_reject, "worse");
  EXPECT_EQ(s.rejected_unknown_peer, 1u);
  EXPECT_EQ(s.refused_registrations, 2u);
  EXPECT_EQ(s.process_drops, 1u);
  EXPECT_EQ(s.refused_keys, 3u);
  EXPECT_TRUE(s.running);
  EXPECT_EQ(s.endpoints.size(), 1u);
}

}  // namespace
}  // namespace ocelli
