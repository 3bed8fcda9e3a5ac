#include "ocelli/pipeline/evaluation.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

TEST(Evaluation, CountsErrorsSwitchesAndCoverage) {
  // Truth: two markers for 4 frames. Tracks: marker 0 followed by id 10 with a 0.3 mm
  // error; marker 1 by id 11 for two frames then by id 12 (one switch); frame 3 misses
  // marker 1 (coverage 7/8).
  std::vector<TruthRow> truth;
  std::vector<TrackRow> tracks;
  for (int f = 0; f < 4; ++f) {
    truth.push_back({f, f * 0.1, 0, Eigen::Vector3d(f, 0, 0)});
    truth.push_back({f, f * 0.1, 1, Eigen::Vector3d(f, 100, 0)});
    tracks.push_back({f, f * 0.1, 10, Eigen::Vector3d(f + 0.3, 0, 0), 4, 0});
    if (f < 3) tracks.push_back({f, f * 0.1, f < 2 ? 11 : 12, Eigen::Vector3d(f, 100, 0), 4, 0});
  }
  tracks.push_back({3, 0.3, 99, Eigen::Vector3d(500, 500, 500), 2, 0});  // a ghost
  const EvaluationSummary s = EvaluateTracks(tracks, truth);
  EXPECT_EQ(s.frames, 4);
  EXPECT_EQ(s.truth_instances, 8);
  EXPECT_EQ(s.matched_instances, 7);
  EXPECT_NEAR(s.coverage, 7.0 / 8.0, 1e-12);
  EXPECT_EQ(s.id_switches, 1);
  EXPECT_EQ(s.false_instances, 1);
  EXPECT_NEAR(s.max_error_mm, 0.3, 1e-12);
  EXPECT_NEAR(s.rmse_mm, std::sqrt(4 * 0.09 / 7), 1e-12);
}

}  // namespace
}  // namespace ocelli
