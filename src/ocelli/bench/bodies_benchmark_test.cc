#include "ocelli/bench/bodies_benchmark.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

// A tiny run: the four rows, every body found in every frame set by every method, and the
// poses as close to the truth as the points' noise (0.05 mm per axis) allows.
TEST(BodiesBench, QuickRunFindsEveryBody) {
  BodiesBenchOptions o;
  o.frame_sets = 4;
  o.seconds_per_row = 0.001;
  const BodiesBenchResult r = RunBodiesBench(o);
  ASSERT_EQ(r.rows.size(), 4u);
  for (const BodiesBenchRow& row : r.rows) {
    SCOPED_TRACE(row.method);
    EXPECT_GE(row.frame_sets, 8);
    EXPECT_GT(row.mean_us, 0);
    EXPECT_DOUBLE_EQ(row.found_fraction, 1.0);
    EXPECT_LT(row.position_rmse_mm, 0.15);
  }
}

}  // namespace
}  // namespace ocelli
