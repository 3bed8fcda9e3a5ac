#include "ocelli/experiment/paper_tracking.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace ocelli {
namespace {

namespace fs = std::filesystem;

// Two short runs (one sphere on the s-curve, three on the XY circle) at the papers' 12
// frame sets/s. Ground truth: the simulator's positions and analytic velocities. The
// position error is the detector's (0.01 px at 1.2 m, ~0.01 mm); the velocity is the
// 3-D filter's estimate, whose error at 12 frame sets/s is a few mm/s at most here.
TEST(PaperTracking, ShortRunsGiveSmallErrorsAndRealPlots) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_paper_tracking";
  fs::remove_all(dir);
  PaperTrackingOptions o;
  o.out_dir = dir.string();
  o.max_frames = 60;
  o.runs = {"paper-scurve-y-1", "paper-circle-xy-3"};
  o.accuracy_table = false;  // its own test below
  auto rep = RunPaperTrackingExperiment(o);
  ASSERT_TRUE(rep.ok()) << rep.status().message();
  ASSERT_EQ(rep->runs.size(), 2u);
  for (const PaperRunErrors& e : rep->runs) {
    SCOPED_TRACE(e.run);
    EXPECT_EQ(e.frames, 60);
    EXPECT_EQ(e.coverage, 1.0);
    EXPECT_EQ(e.id_switches, 0);
    EXPECT_LT(e.position_mean_mm, 0.03);
    EXPECT_LT(e.position_max_mm, 0.1);
    EXPECT_GT(e.position_mean_mm, 0.0);  // measured, not copied from the truth
    EXPECT_LT(e.velocity_mean_mm_per_s, 2.0);
    for (const char* s : {"_path.png", "_position.png", "_velocity.png", "_error.png"}) {
      const cv::Mat png = cv::imread((dir / (e.run + s)).string());
      ASSERT_FALSE(png.empty()) << e.run << s;
      EXPECT_EQ(png.cols, 1000);
      EXPECT_EQ(png.rows, 750);
      // Not a blank page: gnuplot drew lines and points in colour.
      cv::Scalar mean, sd;
      cv::meanStdDev(png, mean, sd);
      EXPECT_GT(sd[0], 10.0);
    }
  }
  EXPECT_EQ(rep->runs[1].markers, 3);
  std::ifstream md(dir / "report.md");
  std::stringstream text;
  text << md.rdbuf();
  EXPECT_NE(text.str().find("paper 1 fig. 10"), std::string::npos);
  EXPECT_NE(text.str().find("![velocity](paper-circle-xy-3_velocity.png)"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "errors.csv"));
  fs::remove_all(dir);
}

TEST(PaperTracking, UnknownRunsAndMissingFoldersAreRefused) {
  PaperTrackingOptions o;
  o.out_dir = (fs::temp_directory_path() / "ocelli_paper_tracking_bad").string();
  o.runs = {"paper-spiral-1"};
  auto r = RunPaperTrackingExperiment(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("paper-spiral-1"), std::string::npos);
  o.runs = {};
  o.out_dir = "";
  EXPECT_FALSE(RunPaperTrackingExperiment(o).ok());
}

}  // namespace
}  // namespace ocelli

namespace ocelli {
namespace {

// The accuracy table with the rig calibrated from the rendered paper-board images (Zhang,
// Tsai) and put in the simulator's world by the floor board: the goal is 0.1 mm mean
// with 4 cameras. With the true rig the detector's corners give ~0.007 mm; a calibration
// from the same 32 images cannot do better, and should not be far worse.
TEST(PaperTracking, AccuracyTableWithTheCalibratedRigs) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_paper_accuracy";
  fs::remove_all(dir);
  PaperTrackingOptions o;
  o.out_dir = dir.string();
  o.max_frames = 5;
  o.runs = {"paper-scurve-y-1"};
  auto rep = RunPaperTrackingExperiment(o);
  ASSERT_TRUE(rep.ok()) << rep.status().message();
  ASSERT_EQ(rep->accuracy.size(), 4u);                   // the papers', true rig, Zhang, Tsai
  EXPECT_NEAR(rep->accuracy[0].mean4_mm, 0.0831, 1e-9);  // Table 1 as published
  for (size_t i = 1; i < rep->accuracy.size(); ++i) {
    const PaperAccuracyColumn& c = rep->accuracy[i];
    SCOPED_TRACE(c.calibration);
    EXPECT_EQ(c.error, "");
    std::printf("%s: rms %.4f px, 4 cameras mean %.4f mm max %.4f mm, 3: %.4f, 2: %.4f\n",
                c.calibration.c_str(), c.rms_px, c.mean4_mm, c.max4_mm, c.mean3_mm, c.mean2_mm);
    EXPECT_GT(c.mean4_mm, 0);
    EXPECT_LE(c.mean4_mm, 0.1);
    EXPECT_LE(c.mean2_mm, 0.2);
  }
  std::ifstream in(dir / "report.md");
  std::stringstream md;
  md << in.rdbuf();
  EXPECT_NE(md.str().find("## Accuracy (Table 1) with the calibrated rig"), std::string::npos);
  EXPECT_NE(md.str().find("| Tsai | "), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "rig_zhang.yaml"));
  EXPECT_TRUE(fs::exists(dir / "rig_tsai.yaml"));
  EXPECT_FALSE(fs::exists(dir / "board"));  // the rendered images are not left behind
}

}  // namespace
}  // namespace ocelli
