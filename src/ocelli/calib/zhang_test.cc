// Zhang's method against Zhang's own data and result, and against cv::calibrateCamera
// on OpenCV's left*.jpg; the modified radial model on synthetic data with known truth.
#include "ocelli/calib/zhang.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

const std::string kData = OCELLI_TEST_DATA_DIR;

std::vector<ViewCorrespondences> ZhangViews() {
  std::vector<std::string> data;
  for (int i = 1; i <= 5; ++i)
    data.push_back(kData + "/zhang-1998/data" + std::to_string(i) + ".txt");
  Result<std::vector<ViewCorrespondences>> v = ReadZhangData(kData + "/zhang-1998/Model.txt", data);
  EXPECT_TRUE(v.ok()) << v.status().message();
  return v.ok() ? *v : std::vector<ViewCorrespondences>{};
}

// Zhang's published result (Calib.txt): alpha 832.5, beta 832.53, gamma 0.204494,
// u0 303.959, v0 206.585, k1 -0.228601, k2 0.190353.
TEST(Zhang, ReproducesZhangsPublishedResultOnHisData) {
  const std::vector<ViewCorrespondences> views = ZhangViews();
  ASSERT_EQ(views.size(), 5u);
  ASSERT_EQ(views[0].points.size(), 256u);
  Result<CalibrationResult> r = CalibrateZhang(views, 640, 480);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const std::vector<double>& p = r->camera.params;
  std::printf(
      "zhang on Zhang's data: alpha %.4f beta %.4f gamma %.6f u0 %.4f v0 %.4f k1 %.6f "
      "k2 %.6f rms %.4f px (closed form alpha %.3f beta %.3f gamma %.4f u0 %.3f v0 %.3f)\n",
      p[0], p[1], p[2], p[3], p[4], p[5], p[6], r->rms_px, r->initial_params[0],
      r->initial_params[1], r->initial_params[2], r->initial_params[3], r->initial_params[4]);
  EXPECT_NEAR(p[0], 832.5, 832.5e-3);
  EXPECT_NEAR(p[1], 832.53, 832.53e-3);
  EXPECT_NEAR(p[3], 303.959, 303.959e-3);
  EXPECT_NEAR(p[4], 206.585, 206.585e-3);
  EXPECT_NEAR(p[2], 0.204494, 0.01);
  EXPECT_NEAR(p[5], -0.228601, 1e-3);
  EXPECT_NEAR(p[6], 0.190353, 1e-3);
  // His view 1 pose (inches): t = (-3.84019, 3.65164, 12.791).
  EXPECT_LT((r->cam_from_board[0].translation - Eigen::Vector3d(-3.84019, 3.65164, 12.791)).norm(),
            0.01);
  // Standard deviations exist and are small but not zero.
  ASSERT_EQ(r->param_stddev.size(), 7u);
  for (int k = 0; k < 7; ++k) EXPECT_GT(r->param_stddev[k], 0) << k;
  EXPECT_LT(r->param_stddev[0], 5.0);
  EXPECT_LT(r->rms_px, 0.5);
}

// Synthetic planar views with known truth for a model; noise-free, so the calibration
// must return the truth (up to the solver's tolerance).
std::vector<ViewCorrespondences> SyntheticViews(const Camera& truth, int n_views, double noise_px,
                                                std::vector<Rigid3d>* poses) {
  std::mt19937 rng(1234);
  std::normal_distribution<double> noise(0, noise_px);
  std::uniform_real_distribution<double> ang(-0.6, 0.6);
  std::vector<ViewCorrespondences> views;
  for (int i = 0; i < n_views; ++i) {
    Eigen::Vector3d axis = DrawVector3(ang, rng).cwiseProduct(Eigen::Vector3d(1, 1, 0.2));
    const Eigen::Matrix3d R = Eigen::AngleAxisd(axis.norm(), axis.normalized()).toRotationMatrix();
    const Eigen::Vector3d t = Eigen::Vector3d(-60, -60, 500) +
                              DrawVector3(ang, rng).cwiseProduct(Eigen::Vector3d(10, 10, 50));
    const Rigid3d pose(R, t);
    ViewCorrespondences v;
    v.view = i;
    v.name = "synthetic " + std::to_string(i);
    for (int a = 0; a < 7; ++a) {
      for (int b = 0; b < 7; ++b) {
        const Eigen::Vector3d p(b * 20.0, a * 20.0, 0);
        const Eigen::Vector3d pc = pose * p;
        const Eigen::Vector2d uv = truth.ImgFromCam(pc);
        v.points.push_back(p);
        v.pixels.push_back(uv + DrawVector2(noise, rng));
      }
    }
    views.push_back(v);
    if (poses) poses->push_back(pose);
  }
  return views;
}

TEST(Zhang, ModifiedRadialModelRecoversTruth) {
  Camera truth;
  truth.model_id = CameraModelId::kZhangInverse;
  truth.width = 640;
  truth.height = 480;
  truth.params = {1190, 1187, 0.5, 322, 241, 0.12, -0.05};
  std::vector<Rigid3d> poses;
  const auto views = SyntheticViews(truth, 8, 0.0, &poses);
  ZhangOptions opts;
  opts.model = CameraModelId::kZhangInverse;
  Result<CalibrationResult> r = CalibrateZhang(views, 640, 480, opts);
  ASSERT_TRUE(r.ok()) << r.status().message();
  for (int k = 0; k < 7; ++k) {
    EXPECT_NEAR(r->camera.params[k], truth.params[k], 1e-6 * (1 + std::abs(truth.params[k]))) << k;
  }
  EXPECT_LT(r->rms_px, 1e-6);
  EXPECT_LT((r->cam_from_board[3].translation - poses[3].translation).norm(), 1e-6);
  // Reconstruction direction is closed form: pixel -> ray needs no iteration, and it
  // inverts the projection.
  const Eigen::Vector2d uv = r->camera.ImgFromCam({100, -80, 600});
  const Eigen::Vector2d xy = r->camera.CamFromImg(uv);
  EXPECT_NEAR(xy.x(), 100.0 / 600, 1e-12);
  EXPECT_NEAR(xy.y(), -80.0 / 600, 1e-12);
}

TEST(Zhang, NoisyDataGivesStddevsThatCoverTheError) {
  Camera truth;
  truth.model_id = CameraModelId::kZhang;
  truth.width = 640;
  truth.height = 480;
  truth.params = {1190, 1187, 0.0, 322, 241, -0.2, 0.1};
  const auto views = SyntheticViews(truth, 10, 0.1, nullptr);
  Result<CalibrationResult> r = CalibrateZhang(views, 640, 480);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->param_stddev.size(), 7u);
  EXPECT_NEAR(r->rms_px, 0.1 * std::sqrt(2.0), 0.03);  // 2-D noise of 0.1 px per axis
  for (int k = 0; k < 7; ++k) {
    // Within 4 sigma of the truth, and the sigma is meaningful (not huge).
    EXPECT_LT(std::abs(r->camera.params[k] - truth.params[k]), 4 * r->param_stddev[k]) << k;
  }
  EXPECT_LT(r->param_stddev[0], 5.0);
}

TEST(Zhang, DegenerateInputsAreErrorsNotResults) {
  Camera truth;
  truth.model_id = CameraModelId::kZhang;
  truth.width = 640;
  truth.height = 480;
  truth.params = {1190, 1187, 0.0, 322, 241, -0.2, 0.1};
  auto views = SyntheticViews(truth, 6, 0.05, nullptr);
  // Too few views.
  EXPECT_EQ(CalibrateZhang({views[0], views[1]}, 640, 480).status().code(),
            StatusCode::kDegenerate);
  // Points off the plane.
  auto bent = views;
  bent[1].points[5].z() = 3;
  EXPECT_EQ(CalibrateZhang(bent, 640, 480).status().code(), StatusCode::kInvalidArgument);
  // All views the same pose (translated copies of one view): no constraint on the camera.
  std::vector<ViewCorrespondences> same;
  for (int i = 0; i < 4; ++i) {
    ViewCorrespondences v = views[0];
    for (auto& p : v.pixels) p += Eigen::Vector2d(0.01 * i, 0);
    same.push_back(v);
  }
  Result<CalibrationResult> r = CalibrateZhang(same, 640, 480);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDegenerate) << r.status().message();
}

// OpenCV's left*.jpg (9x6 inner corners): same corners through cv::calibrateCamera with
// k1, k2 only (CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3; no skew in OpenCV, so gamma = 0
// here): our RMS no worse than OpenCV's + 0.001 px, intrinsics within 0.5 %.
TEST(Zhang, MatchesOpenCVCalibrateCameraOnLeftImages) {
  const cv::Size pattern(9, 6);
  const double square = 25.0;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  std::vector<ViewCorrespondences> views;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char name[64];
    std::snprintf(name, sizeof(name), "/opencv-left-right-chessboard/left%02d.jpg", i);
    const cv::Mat im = cv::imread(kData + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(im.empty()) << name;
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(im, pattern, corners,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      continue;
    }
    cv::cornerSubPix(im, corners, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
    std::vector<cv::Point3f> o;
    ViewCorrespondences v;
    v.name = name;
    for (int r = 0; r < pattern.height; ++r) {
      for (int c = 0; c < pattern.width; ++c) {
        o.emplace_back(c * square, r * square, 0);
        v.points.emplace_back(c * square, r * square, 0);
        const cv::Point2f& q = corners[r * pattern.width + c];
        v.pixels.emplace_back(q.x, q.y);
      }
    }
    obj.push_back(o);
    img.push_back(corners);
    views.push_back(v);
  }
  ASSERT_GE(views.size(), 10u);
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const double cv_rms = cv::calibrateCamera(
      obj, img, cv::Size(640, 480), K, dist, rvecs, tvecs,
      cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  ZhangOptions opts;
  opts.fix_skew = true;
  Result<CalibrationResult> r = CalibrateZhang(views, 640, 480, opts);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const std::vector<double>& p = r->camera.params;
  std::printf(
      "left*.jpg (%zu views): ours fx %.3f fy %.3f cx %.3f cy %.3f k1 %.5f k2 %.5f rms "
      "%.5f | OpenCV fx %.3f fy %.3f cx %.3f cy %.3f k1 %.5f k2 %.5f rms %.5f\n",
      views.size(), p[0], p[1], p[3], p[4], p[5], p[6], r->rms_px, K.at<double>(0, 0),
      K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2), dist.at<double>(0),
      dist.at<double>(1), cv_rms);
  EXPECT_LE(r->rms_px, cv_rms + 0.001);
  EXPECT_EQ(p[2], 0.0);
  EXPECT_NEAR(p[0], K.at<double>(0, 0), 0.005 * K.at<double>(0, 0));
  EXPECT_NEAR(p[1], K.at<double>(1, 1), 0.005 * K.at<double>(1, 1));
  EXPECT_NEAR(p[3], K.at<double>(0, 2), 0.005 * K.at<double>(0, 2));
  EXPECT_NEAR(p[4], K.at<double>(1, 2), 0.005 * K.at<double>(1, 2));
}

TEST(Correspondences, CsvRoundTripAndErrors) {
  const auto views = ZhangViews();
  const std::string path = ::testing::TempDir() + "/zhang.csv";
  ASSERT_TRUE(WriteCorrespondencesCsv(path, views).ok());
  Result<std::vector<ViewCorrespondences>> back = ReadCorrespondencesCsv(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->size(), views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    ASSERT_EQ((*back)[i].points.size(), views[i].points.size());
    EXPECT_EQ((*back)[i].pixels[17], views[i].pixels[17]);
    EXPECT_EQ((*back)[i].points[200], views[i].points[200]);
  }
  const std::string bad = ::testing::TempDir() + "/bad.csv";
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs("view,x,y,z,u,v\n0,1,2,0,3,4\n0,1,2,0,nan,4\n", f);
    std::fclose(f);
  }
  Result<std::vector<ViewCorrespondences>> e = ReadCorrespondencesCsv(bad);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("bad.csv:3"), std::string::npos) << e.status().message();
}

// Found by fuzz/correspondences_fuzzer: a view number beyond int's range (2e65) was
// converted to int (undefined behaviour, UBSan's report); now it is a named error.
TEST(Correspondences, AViewNumberBeyondAnIndexIsAnError) {
  const std::string path =
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/correspondences/view-2e65.csv";
  Result<std::vector<ViewCorrespondences>> r = ReadCorrespondencesCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("view-2e65.csv:3: view '2e65'"), std::string::npos)
      << r.status().message();
  const std::string negative = ::testing::TempDir() + "/negative-view.csv";
  {
    std::FILE* f = std::fopen(negative.c_str(), "w");
    std::fputs("view,x,y,z,u,v\n-1,1,2,0,3,4\n", f);
    std::fclose(f);
  }
  EXPECT_FALSE(ReadCorrespondencesCsv(negative).ok());
}

}  // namespace
}  // namespace ocelli
