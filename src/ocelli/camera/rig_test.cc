// Rig files: round trip, one-line errors naming file and key, OpenCV compatibility.
#include "ocelli/camera/rig.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>

namespace ocelli {
namespace {

std::string TempPath(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "ocelli_rig_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

Rig MakeRig() {
  Rig rig;
  const std::vector<std::pair<CameraModelId, std::vector<double>>> models = {
      {CameraModelId::kPinhole, {1190, 1185, 321.5, 238.25}},
      {CameraModelId::kZhang, {832.5, 832.53, 0.204494, 303.959, 206.585, -0.228601, 0.190353}},
      {CameraModelId::kZhangInverse, {832.5, 832.53, 0, 303.959, 206.585, 0.22, -0.1}},
      {CameraModelId::kOpenCV,
       {535.9, 536.1, 342.28, 235.57, -0.266, -0.0386, 0.00178, -0.00028, 0.2384}},
      {CameraModelId::kTsai,
       {69.974574039, -6.0670974902e-04, 262.41093943, 212.45332863, 1.0001750178, 0.023, 0.023,
        576, 576}},
  };
  int k = 0;
  for (const auto& [id, params] : models) {
    Camera cam;
    cam.camera_id = CameraId(10 + k);
    cam.model_id = id;
    cam.width = 640;
    cam.height = 480;
    cam.params = params;
    cam.cam_from_world =
        LookAt({1200.0 * std::cos(k), 1200.0 * std::sin(k), 400.0 + 10 * k}, {0, 0, 0}, {0, 0, 1});
    rig.cameras.push_back(cam);
    ++k;
  }
  return rig;
}

TEST(RigFile, WriteReadRoundTripEveryModel) {
  const Rig rig = MakeRig();
  const std::string path = TempPath("roundtrip.yaml");
  ASSERT_TRUE(WriteRig(path, rig).ok());
  Result<Rig> back = ReadRig(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->cameras.size(), rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& a = rig.cameras[i];
    const Camera& b = back->cameras[i];
    EXPECT_EQ(a.camera_id, b.camera_id);
    EXPECT_EQ(a.model_id, b.model_id);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    ASSERT_EQ(a.params.size(), b.params.size());
    // OpenCV writes doubles with 16 significant digits.
    for (size_t p = 0; p < a.params.size(); ++p) {
      EXPECT_NEAR(a.params[p], b.params[p], 1e-14 * (1 + std::abs(a.params[p])));
    }
    EXPECT_LT((a.cam_from_world.ToMatrix4() - b.cam_from_world.ToMatrix4()).norm(), 1e-9);
  }
  EXPECT_EQ(back->IndexOf(CameraId(12)), 2);
  EXPECT_EQ(back->Find(CameraId(99)), nullptr);
}

// A file written by us is an OpenCV calibration file: camera_matrix and
// distortion_coefficients read with cv::FileStorage give K and OpenCV's (k1 k2 p1 p2 k3).
TEST(RigFile, ReadableByOpenCVFileStorage) {
  const Rig rig = MakeRig();
  const std::string path = TempPath("opencv.yaml");
  ASSERT_TRUE(WriteRig(path, rig).ok());
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::FileNode cams = fs["cameras"];
  ASSERT_TRUE(cams.isSeq());
  ASSERT_EQ(static_cast<int>(cams.size()), 5);
  const cv::FileNode c3 = cams[3];  // the opencv model
  EXPECT_EQ(static_cast<std::string>(c3["model"]), "opencv");
  cv::Mat K, d, T;
  c3["camera_matrix"] >> K;
  c3["distortion_coefficients"] >> d;
  c3["cam_from_world"] >> T;
  ASSERT_EQ(K.rows, 3);
  ASSERT_EQ(K.cols, 3);
  ASSERT_EQ(d.total(), 5u);
  ASSERT_EQ(T.rows, 4);
  const std::vector<double>& p = rig.cameras[3].params;
  EXPECT_DOUBLE_EQ(K.at<double>(0, 0), p[0]);
  EXPECT_DOUBLE_EQ(K.at<double>(1, 1), p[1]);
  EXPECT_DOUBLE_EQ(K.at<double>(0, 2), p[2]);
  EXPECT_DOUBLE_EQ(K.at<double>(1, 2), p[3]);
  EXPECT_DOUBLE_EQ(K.at<double>(2, 2), 1.0);
  for (int k = 0; k < 5; ++k) EXPECT_DOUBLE_EQ(d.at<double>(k), p[4 + k]);
  EXPECT_EQ(static_cast<int>(c3["image_width"]), 640);
  // Zhang with skew: K carries gamma; no exact OpenCV distortion, so none is written.
  const cv::FileNode c1 = cams[1];
  c1["camera_matrix"] >> K;
  EXPECT_DOUBLE_EQ(K.at<double>(0, 1), 0.204494);
  EXPECT_TRUE(c1["distortion_coefficients"].empty());
}

// A hand-written OpenCV-style file (no 'parameters') is read from the OpenCV keys.
constexpr const char* kGood = R"(%YAML:1.0
---
cameras:
  - id: 3
    model: opencv
    image_width: 640
    image_height: 480
    camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 500., 0., 320., 0., 510., 240., 0., 0., 1. ]
    distortion_coefficients: !!opencv-matrix
      rows: 1
      cols: 5
      dt: d
      data: [ -0.1, 0.01, 0.001, 0.002, 0.0 ]
    cam_from_world: !!opencv-matrix
      rows: 4
      cols: 4
      dt: d
      data: [ 1., 0., 0., 10., 0., 1., 0., 20., 0., 0., 1., 1000., 0., 0., 0., 1. ]
)";

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path) << text;
  return path;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(RigFile, ReadsOpenCVKeysWithoutParameters) {
  Result<Rig> rig = ReadRig(WriteText("good.yaml", kGood));
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  const Camera& c = rig->cameras.at(0);
  EXPECT_EQ(c.camera_id, CameraId(3));
  EXPECT_EQ(c.params, (std::vector<double>{500, 510, 320, 240, -0.1, 0.01, 0.001, 0.002, 0.0}));
  EXPECT_NEAR((c.CenterInWorld() - Eigen::Vector3d(-10, -20, -1000)).norm(), 0, 1e-12);
}

struct BadCase {
  const char* name;
  std::string text;
  const char* key;  // the message must name it
};

TEST(RigFile, ErrorsAreOneLineNamingFileAndKey) {
  const std::string s = kGood;
  const std::vector<BadCase> cases = {
      {"missing_matrix.yaml", Replace(s, "camera_matrix:", "camera_matrx:"), "camera_matrix"},
      {"missing_width.yaml", Replace(s, "image_width: 640", "imagewidth: 640"), "image_width"},
      {"wrong_size.yaml",
       Replace(s,
               "rows: 4\n      cols: 4\n      dt: d\n      data: [ 1., 0., 0., 10., 0., 1., 0., "
               "20., 0., 0., 1., 1000., 0., 0., 0., 1. ]",
               "rows: 3\n      cols: 4\n      dt: d\n      data: [ 1., 0., 0., 10., 0., 1., 0., "
               "20., 0., 0., 1., 1000. ]"),
       "cam_from_world"},
      {"nan.yaml", Replace(s, "500., 0., 320.", ".nan, 0., 320."), "camera_matrix"},
      {"unknown_model.yaml", Replace(s, "model: opencv", "model: fisheye"), "fisheye"},
      {"missing_model.yaml", Replace(s, "model: opencv", "modl: opencv"), "model"},
      {"no_cameras.yaml", "%YAML:1.0\n---\ncams: []\n", "cameras"},
      {"nan_param.yaml",
       Replace(s, "    cam_from_world:",
               "    parameters: {fx: .nan, fy: 1., cx: 1., cy: 1., k1: 0., k2: 0., p1: 0., p2: "
               "0., k3: 0.}\n    cam_from_world:"),
       "parameters.fx"},
      {"missing_param.yaml",
       Replace(s, "    cam_from_world:",
               "    parameters: {fx: 1., fy: 1., cx: 1., cy: 1., k1: 0., k2: 0., p1: 0., p2: "
               "0.}\n    cam_from_world:"),
       "parameters.k3"},
  };
  for (const BadCase& c : cases) {
    const std::string path = WriteText(c.name, c.text);
    Result<Rig> rig = ReadRig(path);
    ASSERT_FALSE(rig.ok()) << c.name;
    const std::string& msg = rig.status().message();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.key), std::string::npos) << c.name << ": " << msg;
  }
  Result<Rig> missing = ReadRig(TempPath("does_not_exist.yaml"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("does_not_exist.yaml"), std::string::npos);
}

// Found by fuzz/rig_yaml_fuzzer: "cols:(4" (a typo) left OpenCV with a garbage column
// count, and it tried to allocate 64 GiB for the matrix before reading its data. To
// yaml-cpp, which reads rig files now, the typo is a syntax error on its line; and a
// header that parses but disagrees with its data is an error naming the file and the key.
TEST(RigFile, AMatrixHeaderThatDisagreesWithItsDataIsAnError) {
  const std::string found =
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/rig_yaml/cols-not-a-number.yaml";
  Result<Rig> rig = ReadRig(found);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.status().message().find(found + ":19: not YAML"), std::string::npos)
      << rig.status().message();
  const std::string four = "rows: 4\n      cols: 4\n";
  for (const std::string& header : {std::string("rows: 4\n      cols: 400000\n"),
                                    std::string("rows: 2000000000\n      cols: 2000000000\n"),
                                    std::string("rows: 4\n      cols: -4\n")}) {
    const std::string path = WriteText("header.yaml", Replace(kGood, four, header));
    Result<Rig> bad = ReadRig(path);
    ASSERT_FALSE(bad.ok()) << header;
    EXPECT_NE(bad.status().message().find(path + ": camera 3: key 'cam_from_world': rows "),
              std::string::npos)
        << bad.status().message();
    EXPECT_NE(bad.status().message().find("does not match its 16 values"), std::string::npos)
        << bad.status().message();
  }
}

// Found by fuzz/rig_yaml_fuzzer: an empty key (": t d d") made OpenCV's YAML parser throw
// std::length_error, which ReadRig (catching only cv::Exception) let out. Now a syntax
// error naming the file and the line.
TEST(RigFile, WhatOpenCVsParserThrowsIsAnError) {
  const std::string found =
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/rig_yaml/empty-key.yaml";
  Result<Rig> rig = ReadRig(found);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.status().message().find(found + ":13: not YAML"), std::string::npos)
      << rig.status().message();
}

// Found by fuzz/rig_yaml_fuzzer: on this 52-byte file (a plain scalar continued on an
// indented line) OpenCV 4.6's cv::FileStorage constructor never returns. Rig files are
// now parsed with yaml-cpp; the file is a scalar, not a rig: a named error at once.
TEST(RigFile, AFileOpenCVsParserHangsOnIsAnError) {
  const std::string found =
      std::string(OCELLI_TEST_DATA_DIR) + "/fuzz-regressions/rig_yaml/opencv-parser-hang.yaml";
  Result<Rig> rig = ReadRig(found);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.status().message().find(found + ": missing key 'cameras'"), std::string::npos)
      << rig.status().message();
}

TEST(RigFile, ASyntaxErrorNamesTheLine) {
  const std::string path =
      WriteText("syntax.yaml", "%YAML:1.0\n---\ncameras:\n  - id: 0\n    model: [opencv\n");
  Result<Rig> rig = ReadRig(path);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.status().message().find(path + ":"), std::string::npos) << rig.status().message();
  EXPECT_NE(rig.status().message().find("not YAML"), std::string::npos) << rig.status().message();
}

// A one-camera file as OpenCV's own calibration samples write it: distortion as a 5x1
// column, no `parameters`.
TEST(RigFile, ReadsAColumnOfDistortionCoefficients) {
  std::string s = kGood;
  const size_t at = s.find("rows: 1\n");
  ASSERT_NE(at, std::string::npos);
  s.replace(at, 8, "rows: 5\n");
  const size_t cols = s.find("cols: 5\n", at);
  ASSERT_NE(cols, std::string::npos);
  s.replace(cols, 8, "cols: 1\n");
  Result<Rig> rig = ReadRig(WriteText("column.yaml", s));
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_EQ(rig->cameras.at(0).params,
            (std::vector<double>{500, 510, 320, 240, -0.1, 0.01, 0.001, 0.002, 0.0}));
}

TEST(RigFile, WriteRefusesAnInvalidCamera) {
  Rig rig = MakeRig();
  rig.cameras[1].params[0] = std::nan("");
  const std::string path = TempPath("invalid.yaml");
  const Status s = WriteRig(path, rig);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("camera 11"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace ocelli
