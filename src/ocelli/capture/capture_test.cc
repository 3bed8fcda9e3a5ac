#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "ocelli/capture/dir_source.h"
#include "ocelli/capture/sim_source.h"
#include "ocelli/capture/video_source.h"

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

// Writes DIR/cam<id>.avi (MJPEG, what OpenCV writes without any codec library): frame k
// is grey 20 with a 12x12 white square whose left edge is at x = 8 + 4k (camera 0) or
// 8 + 3k (camera 1), so a frame's index can be read back from its content.
int SquareX(int cam, int k) { return 8 + (cam == 0 ? 4 : 3) * k; }

void WriteVideo(const fs::path& path, int cam, int frames) {
  cv::VideoWriter w(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                    cv::Size(96, 64), /*isColor=*/false);
  ASSERT_TRUE(w.isOpened()) << path;
  for (int k = 0; k < frames; ++k) {
    cv::Mat img(64, 96, CV_8UC1, cv::Scalar(20));
    img(cv::Rect(SquareX(cam, k), 20, 12, 12)).setTo(255);
    w.write(img);
  }
}

// The square's left edge in a decoded frame (JPEG blurs it by a grey level or two).
int FoundSquareX(const cv::Mat& img) {
  cv::Mat row = img.row(26);
  for (int x = 0; x < row.cols; ++x) {
    if (row.at<uint8_t>(x) > 137) return x;
  }
  return -1;
}

TEST(Capture, VideoSourceReadsEveryCameraFrameByFrameAndSeeks) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_capture_video";
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteVideo(dir / "cam0.avi", 0, 10);
  WriteVideo(dir / "cam1.avi", 1, 8);
  auto src = VideoSource::Open(dir.string(), {});
  ASSERT_TRUE(src.ok()) << src.status().message();
  ASSERT_EQ((*src)->cameras(), (std::vector<CameraId>{CameraId(0), CameraId(1)}));
  EXPECT_EQ((*src)->num_frames(), 8);  // the shorter file
  EXPECT_NEAR((*src)->fps(), 25.0, 1e-6);
  for (int k = 0; k < 8; ++k) {
    const std::vector<CapturedFrame> f = (*src)->Capture(k);
    ASSERT_EQ(f.size(), 2u);
    for (int c = 0; c < 2; ++c) {
      ASSERT_TRUE(f[c].status.ok()) << f[c].status.message();
      ASSERT_EQ(f[c].image.type(), CV_8UC1);
      EXPECT_EQ(f[c].image.size(), cv::Size(96, 64));
      EXPECT_EQ(FoundSquareX(f[c].image), SquareX(c, k)) << "camera " << c << " frame " << k;
      EXPECT_NEAR(f[c].time_s, k / 25.0, 1e-9);
    }
  }
  // Back to frame 2, then past the end: named, per camera.
  const std::vector<CapturedFrame> again = (*src)->Capture(2);
  EXPECT_EQ(FoundSquareX(again[0].image), SquareX(0, 2));
  EXPECT_EQ(FoundSquareX(again[1].image), SquareX(1, 2));
  const std::vector<CapturedFrame> end = (*src)->Capture(8);
  ASSERT_EQ(end.size(), 2u);
  EXPECT_FALSE(end[0].status.ok());
  EXPECT_NE(end[1].status.message().find("cam1.avi"), std::string::npos) << end[1].status.message();
}

TEST(Capture, VideoSourceErrorsNameTheFile) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_capture_video_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  EXPECT_EQ(VideoSource::Open(dir.string(), {}).status().code(), StatusCode::kNotFound);
  std::ofstream((dir / "cam0.avi").string()) << "not a video";
  auto bad = VideoSource::Open(dir.string(), {});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("cam0.avi"), std::string::npos) << bad.status().message();
  EXPECT_EQ(VideoSource::Open((dir / "nope").string(), {}).status().code(), StatusCode::kNotFound);
}

// Any image ending of the frame folder reads: a folder of JPEGs (as a phone or another
// tool writes them) gives its frames, JPEG-lossy but the same size and close to the
// original (mean absolute difference under 3 grey levels at quality 95).
TEST(Capture, DirSourceReadsAJpegFolder) {
  const fs::path dir =
      fs::temp_directory_path() / ("ocelli_capture_jpg_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "cam3");
  std::vector<cv::Mat> images;
  for (int k = 0; k < 3; ++k) {
    cv::Mat img(120, 160, CV_8UC1, cv::Scalar(20));
    cv::circle(img, cv::Point(40 + 30 * k, 60), 12, cv::Scalar(230), -1);
    images.push_back(img);
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.jpg", k);
    ASSERT_TRUE(cv::imwrite((dir / "cam3" / name).string(), img, {cv::IMWRITE_JPEG_QUALITY, 95}));
  }
  Result<std::unique_ptr<DirSource>> src = DirSource::Open(dir.string(), DirSourceOptions());
  ASSERT_TRUE(src.ok()) << src.status().message();
  ASSERT_EQ((*src)->cameras(), std::vector<CameraId>{CameraId(3)});
  ASSERT_EQ((*src)->num_frames(), 3);
  for (int k = 0; k < 3; ++k) {
    const std::vector<CapturedFrame> f = (*src)->Capture(k);
    ASSERT_EQ(f.size(), 1u);
    ASSERT_TRUE(f[0].status.ok()) << f[0].status.message();
    ASSERT_EQ(f[0].image.size(), images[k].size());
    cv::Mat diff;
    cv::absdiff(f[0].image, images[k], diff);
    EXPECT_LT(cv::mean(diff)[0], 3.0) << "frame " << k;
  }
  const std::vector<CapturedFrame> past = (*src)->Capture(3);
  EXPECT_FALSE(past[0].status.ok());
  fs::remove_all(dir);
}

TEST(Capture, UnknownCameraIsAnError) {
  auto scenario = LoadScenario("builtin:paper-circle-xy-1");
  ASSERT_TRUE(scenario.ok());
  auto sim = SimSource::Create(std::make_shared<const Scenario>(*scenario), {CameraId(99)}, 1);
  EXPECT_FALSE(sim.ok());
}

}  // namespace
}  // namespace ocelli
