#include "ocelli/bench/associate_benchmark.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ocelli {
namespace {

// Truth: y = 3 x^1.7 has log-log slope 1.7 exactly.
TEST(AssociateBench, LogLogSlopeOfAPowerLaw) {
  std::vector<double> x = {3, 10, 50, 200}, y;
  for (double v : x) y.push_back(3 * std::pow(v, 1.7));
  EXPECT_NEAR(LogLogSlope(x, y), 1.7, 1e-12);
}

// A tiny run: one row per method and size, the optimal solvers optimal on every scene.
TEST(AssociateBench, QuickRunIsConsistent) {
  AssociateBenchOptions o;
  o.marker_counts = {3, 20};
  o.scenes_per_count = 4;
  o.seconds_per_item = 0.001;
  o.papers_max_goals = {10};
  const AssociateBenchResult r = RunAssociateBench(o);
  ASSERT_EQ(r.rows.size(), 2u * 3u);
  ASSERT_EQ(r.methods.size(), 3u);
  for (const AssociateBenchRow& row : r.rows) {
    EXPECT_GT(row.associations_per_s, 0);
    EXPECT_GE(row.scenes, 1);
    if (row.method == "exact" || row.method == "hungarian") {
      EXPECT_EQ(row.optimal_fraction, 1.0) << row.method;
    }
  }
}

}  // namespace
}  // namespace ocelli
