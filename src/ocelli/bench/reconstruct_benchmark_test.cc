#include "ocelli/bench/reconstruct_benchmark.h"

#include <gtest/gtest.h>

namespace ocelli {
namespace {

TEST(BenchmarkReconstruction, SmallRunReportsBothForms) {
  const auto j = BenchmarkReconstruction(3, 4, 30, 1);
  for (const char* form : {"fast", "paper"}) {
    EXPECT_GT(j[form]["framesets_per_s"].get<double>(), 0.0);
    EXPECT_DOUBLE_EQ(j[form]["markers_found_mean"].get<double>(), 3.0);
    EXPECT_EQ(j[form]["id_switches"].get<int>(), 0);
    EXPECT_LT(j[form]["rmse_mm"].get<double>(), 0.5);
  }
}

}  // namespace
}  // namespace ocelli
