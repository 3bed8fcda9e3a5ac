#include "ocelli/app/folder_detection.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "ocelli/camera/rig.h"
#include "ocelli/sim/synthetic.h"

namespace ocelli {
namespace {

TEST(FolderDetection, DetectsAFolderAndReportsBadImagesByName) {
  namespace fs = std::filesystem;
  Camera cam;
  SyntheticFramesOptions fo;
  cam = SyntheticCamera(fo);
  const std::vector<SyntheticFrame> frames = RenderSyntheticFrames(cam, fo, 6);
  const fs::path dir =
      fs::temp_directory_path() / ("ocelli_detect_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "cam0");
  fs::create_directories(dir / "cam1");
  char name[32];
  for (int f = 0; f < 3; ++f) {
    std::snprintf(name, sizeof(name), "%06d.png", f);
    cv::imwrite((dir / "cam0" / name).string(), frames[f].image);
    cv::imwrite((dir / "cam1" / name).string(), frames[3 + f].image);
  }
  std::ofstream(dir / "cam1" / "000003.png") << "not a png";
  cv::imwrite((dir / "cam0" / "000003.png").string(), cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)));
  Rig rig;
  Camera c1 = cam;
  c1.camera_id = CameraId(1);
  rig.cameras = {cam, c1};
  ASSERT_TRUE(WriteRig((dir / "rig.yaml").string(), rig).ok());

  FolderDetectionOptions o;
  o.in_dir = dir.string();
  o.out_csv = (dir / "det.csv").string();
  o.blob.min_radius_px = 3;
  o.blob.max_radius_px = 27;
  o.rig_path = (dir / "rig.yaml").string();
  o.sphere_radius_mm = 10;
  const Result<FolderDetectionSummary> s = DetectFolder(o);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->num_cameras, 2);
  EXPECT_EQ(s->num_frames, 4);
  EXPECT_EQ(s->images_read, 6);
  EXPECT_EQ(s->images_failed, 2);
  ASSERT_EQ(s->errors.size(), 2u);
  std::string all = s->errors[0] + "\n" + s->errors[1];
  EXPECT_NE(all.find("cam1/000003.png: cannot read"), std::string::npos) << all;
  EXPECT_NE(all.find("cam0/000003.png: size 100x100, expected 640x480"), std::string::npos) << all;
  EXPECT_EQ(s->detections, 18);
  EXPECT_EQ(s->corrected, 18);
  // Rows: frame,camera,u,v,r,score, corrected centres = the projected centres.
  std::ifstream in(o.out_csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,camera,u_px,v_px,radius_px,score");
  int rows = 0;
  double worst = 0;
  while (std::getline(in, line)) {
    long long frame, camera;
    double u, v, r, score;
    ASSERT_EQ(
        std::sscanf(line.c_str(), "%lld,%lld,%lf,%lf,%lf,%lf", &frame, &camera, &u, &v, &r, &score),
        6);
    const SyntheticFrame& truth = frames[camera == 0 ? frame : 3 + frame];
    double best = 1e9;
    for (const auto& t : truth.spheres)
      best = std::min(best, (t.projected_center_px - Eigen::Vector2d(u, v)).norm());
    worst = std::max(worst, best);
    ++rows;
  }
  EXPECT_EQ(rows, 18);
  EXPECT_LT(worst, 0.1);
  // Bad options are an error, not a crash.
  FolderDetectionOptions bad = o;
  bad.sphere_radius_mm = 0;
  EXPECT_FALSE(DetectFolder(bad).ok());
  bad = o;
  bad.in_dir = (dir / "missing").string();
  EXPECT_EQ(DetectFolder(bad).status().code(), StatusCode::kNotFound);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ocelli
