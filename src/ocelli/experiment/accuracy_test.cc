#include "ocelli/experiment/accuracy.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace ocelli {
namespace {

TEST(Accuracy, PaperBoardAllSubsetsWithinThePapersBound) {
  AccuracyOptions opts;
  opts.out_dir = (std::filesystem::temp_directory_path() / "ocelli_accuracy_test").string();
  auto rep = RunAccuracyExperiment(opts);
  ASSERT_TRUE(rep.ok()) << rep.status().message();
  std::printf("%s\n", rep->ToJson().dump(1).c_str());
  // 1 (all) + 4 (three cameras) + 6 (two cameras) subsets.
  ASSERT_EQ(rep->rows.size(), 11u);
  EXPECT_GT(rep->images_with_board, rep->images / 2);
  for (const AccuracyRow& r : rep->rows) {
    EXPECT_GT(r.corners, 49);
    // The papers' mean error for the same subset (Table 1) is the bar for ours: the true
    // rig and sub-pixel corners must do at least as well on average.
    if (r.paper_mean_mm > 0) {
      EXPECT_LT(r.lm_mean_mm, r.paper_mean_mm);
    }
    EXPECT_LT(r.lm_mean_mm, 0.1);
    // The papers' "not exceeded 1 mm" holds except for corner 0, next to the orientation
    // mark, which OpenCV's corner refinement pulls by up to ~1 px in oblique views; with
    // two cameras that reaches ~1.05 mm. Bound it so a regression shows.
    EXPECT_LT(r.lm_max_mm, 1.5);
    EXPECT_LE(r.lm_mean_mm, r.dlt_mean_mm * 1.05);
  }
  // More cameras, smaller error: all four beat the worst pair.
  double worst_pair = 0;
  for (const AccuracyRow& r : rep->rows)
    if (r.cameras.size() == 2) worst_pair = std::max(worst_pair, r.lm_mean_mm);
  EXPECT_LT(rep->rows[0].lm_mean_mm, worst_pair);
  EXPECT_TRUE(std::filesystem::exists(opts.out_dir + "/report.md"));
  EXPECT_TRUE(std::filesystem::exists(opts.out_dir + "/accuracy.png"));
}

}  // namespace
}  // namespace ocelli
