#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "ocelli/capture/dir_source.h"
#include "ocelli/capture/sim_source.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

TEST(Capture, DirSourceReadsWhatTheSimulatorWroteBitForBit) {
  auto scenario = LoadScenario("builtin:paper-circle-xy-3");
  ASSERT_TRUE(scenario.ok()) << scenario.status().message();
  const fs::path dir = fs::temp_directory_path() / "ocelli_capture_test";
  fs::remove_all(dir);
  ASSERT_TRUE(WriteSimulation(*scenario, dir.string(), 3, 42).ok());

  auto shared = std::make_shared<const Scenario>(*scenario);
  auto sim = SimSource::Create(shared, {CameraId(1), CameraId(3)}, 42);
  ASSERT_TRUE(sim.ok());
  DirSourceOptions opts;
  opts.cameras = {CameraId(1), CameraId(3)};
  auto files = DirSource::Open(dir.string(), opts);
  ASSERT_TRUE(files.ok()) << files.status().message();
  EXPECT_EQ((*files)->num_frames(), 3);
  ASSERT_EQ((*files)->cameras(), (*sim)->cameras());
  for (int64_t k = 0; k < 3; ++k) {
    auto a = (*sim)->Capture(k);
    auto b = (*files)->Capture(k);
    ASSERT_EQ(a.size(), 2u);
    ASSERT_EQ(b.size(), 2u);
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_TRUE(a[i].status.ok());
      ASSERT_TRUE(b[i].status.ok()) << b[i].status.message();
      EXPECT_EQ(cv::norm(a[i].image, b[i].image, cv::NORM_INF), 0.0);
      EXPECT_NEAR(a[i].time_s, b[i].time_s, 1e-9);  // from truth.csv
    }
  }
}

TEST(Capture, CorruptAndMissingFramesAreNamedAndTheRestGoesOn) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_capture_corrupt";
  fs::remove_all(dir);
  fs::create_directories(dir / "cam0");
  fs::create_directories(dir / "cam1");
  cv::Mat img(48, 64, CV_8UC1, cv::Scalar(10));
  cv::imwrite((dir / "cam0" / "000000.png").string(), img);
  cv::imwrite((dir / "cam1" / "000000.png").string(), img);
  cv::imwrite((dir / "cam0" / "000001.png").string(), img);
  std::ofstream((dir / "cam1" / "000001.png").string()) << "not a png";
  auto src = DirSource::Open(dir.string(), {});
  ASSERT_TRUE(src.ok());
  auto f1 = (*src)->Capture(1);
  ASSERT_EQ(f1.size(), 2u);
  EXPECT_TRUE(f1[0].status.ok());
  EXPECT_FALSE(f1[1].status.ok());
  EXPECT_NE(f1[1].status.message().find("cam1/000001.png"), std::string::npos);
  auto f2 = (*src)->Capture(2);
  EXPECT_FALSE(f2[0].status.ok());  // missing
}

TEST(Capture, UnknownCameraIsAnError) {
  auto scenario = LoadScenario("builtin:paper-circle-xy-1");
  ASSERT_TRUE(scenario.ok());
  auto sim = SimSource::Create(std::make_shared<const Scenario>(*scenario), {CameraId(99)}, 1);
  EXPECT_FALSE(sim.ok());
}

}  // namespace
}  // namespace ocelli
