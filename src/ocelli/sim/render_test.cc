#include "ocelli/sim/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace ocelli {
namespace {

Camera PinholeCamera() {
  Camera cam;
  cam.camera_id = CameraId(0);
  cam.model_id = CameraModelId::kPinhole;
  cam.width = 640;
  cam.height = 480;
  cam.params = {1190.0, 1190.0, 319.5, 239.5};
  return cam;  // identity pose: camera frame = world frame
}

Camera OpenCVCamera() {
  Camera cam = PinholeCamera();
  cam.model_id = CameraModelId::kOpenCV;
  cam.params = {1190.0, 1185.0, 322.0, 236.0, -0.12, 0.08, 0.0004, -0.0003, 0.0};
  return cam;
}

// Analytic image-ellipse of a sphere seen by a pinhole camera: the rays d tangent to the
// sphere (centre c, radius r, camera frame) form the cone (d.c)^2 = (|c|^2 - r^2)|d|^2,
// i.e. d^T Q d = 0 with Q = c c^T - (|c|^2 - r^2) I; in pixels x = K d the conic is
// K^-T Q K^-1. Its centre is -A^-1 b for the conic [A b; b^T e].
struct Ellipse {
  Eigen::Vector2d center;
  double area;
};
Ellipse SphereEllipse(const Camera& cam, const Eigen::Vector3d& c, double r) {
  const Eigen::Matrix3d K = cam.CalibrationMatrix();
  const Eigen::Matrix3d Q =
      c * c.transpose() - (c.squaredNorm() - r * r) * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Kinv = K.inverse();
  Eigen::Matrix3d C = Kinv.transpose() * Q * Kinv;
  const Eigen::Matrix2d A = C.topLeftCorner<2, 2>();
  const Eigen::Vector2d b = C.topRightCorner<2, 1>();
  Ellipse e;
  e.center = -A.inverse() * b;
  // x^T A x = k with k = -(e - b^T A^-1 b): area = pi k / sqrt(det A).
  const double k = -(C(2, 2) - b.dot(A.inverse() * b));
  e.area = std::abs(M_PI * k / std::sqrt(A.determinant()));
  return e;
}

// Intensity centroid above the background, and the summed coverage.
void Centroid(const cv::Mat& f32, double background, Eigen::Vector2d* centroid, double* mass) {
  double m = 0, su = 0, sv = 0;
  for (int y = 0; y < f32.rows; ++y) {
    for (int x = 0; x < f32.cols; ++x) {
      const double w = f32.at<float>(y, x) - background;
      m += w;
      su += w * x;
      sv += w * y;
    }
  }
  *mass = m;
  *centroid = Eigen::Vector2d(su / m, sv / m);
}

RenderOptions CoverageOptions(int s) {
  RenderOptions o;
  o.supersamples_per_axis = s;
  o.background = 0;
  o.foreground = 1;
  o.limb_darkening = 0;
  return o;
}

// Truth: the analytic silhouette ellipse. A flat (coverage) disc's intensity centroid is
// the ellipse's centre and its mass its area; 16x16 supersamples bound the error.
TEST(RenderTest, CentroidMatchesAnalyticEllipseCentre) {
  const Camera cam = PinholeCamera();
  const RenderOptions opts = CoverageOptions(16);
  const std::vector<Eigen::Vector3d> centers = {
      {0, 0, 1200}, {250, 180, 1200}, {-280, 150, 1100}, {230, -150, 900}, {13.7, -41.2, 1250}};
  for (const Eigen::Vector3d& c : centers) {
    SphereInstance s;
    s.marker = MarkerId(1);
    s.center_in_world = c;
    s.radius_mm = 10;
    const cv::Mat img = RenderSpheresFloat(cam, {s}, opts);
    Eigen::Vector2d centroid;
    double mass;
    Centroid(img, 0, &centroid, &mass);
    const Ellipse e = SphereEllipse(cam, c, 10);
    EXPECT_LE((centroid - e.center).norm(), 0.02) << "sphere at " << c.transpose();
    EXPECT_NEAR(mass, e.area, 1e-3 * e.area);
    // The ellipse centre is not the projected centre off-axis; make sure the test can
    // tell them apart where the difference is large enough.
    const Eigen::Vector2d pc = *ProjectedCenter(cam, c);
    if ((pc - e.center).norm() > 0.05) {
      EXPECT_GT((centroid - pc).norm(), 0.03);
    }
  }
}

// Truth: the same scene traced with one exact CamFromImg per supersample (no table),
// for a distorted camera; the table's interpolation must not move the centroid.
std::vector<Camera> DistortedCameras() {
  std::vector<Camera> cams = {OpenCVCamera()};
  Camera zhang = PinholeCamera();
  zhang.model_id = CameraModelId::kZhang;
  zhang.params = {1190.0, 1188.0, 0.5, 321.0, 238.0, -0.1, 0.05};
  cams.push_back(zhang);
  Camera inverse = zhang;
  inverse.model_id = CameraModelId::kZhangInverse;
  inverse.params = {1190.0, 1188.0, 0.0, 321.0, 238.0, 0.1, 0.02};
  cams.push_back(inverse);
  Camera tsai = PinholeCamera();
  tsai.model_id = CameraModelId::kTsai;
  tsai.params = {8.0, 1e-3, 320.0, 240.0, 1.0, 0.0067, 0.0067, 640, 640};
  cams.push_back(tsai);
  return cams;
}

TEST(RenderTest, DistortedRaysMatchExactUndistortion) {
  for (const Camera& cam : DistortedCameras()) {
    SCOPED_TRACE(std::string(CameraModelName(cam.model_id)));
    const int S = 8;
    const RenderOptions opts = CoverageOptions(S);
    const Eigen::Vector3d c(260, 170, 1150);
    const double r = 10;
    SphereInstance s;
    s.center_in_world = c;
    s.radius_mm = r;
    const cv::Mat img = RenderSpheresFloat(cam, {s}, opts);
    cv::Mat exact(cam.height, cam.width, CV_32F, cv::Scalar(0));
    const std::optional<cv::Rect> box = SphereImageBox(cam, c, r);
    ASSERT_TRUE(box.has_value());
    for (int y = box->y; y < box->y + box->height; ++y) {
      for (int x = box->x; x < box->x + box->width; ++x) {
        int hits = 0;
        for (int b = 0; b < S; ++b) {
          for (int a = 0; a < S; ++a) {
            const Eigen::Vector2d xy =
                cam.CamFromImg(Eigen::Vector2d(x - 0.5 + (a + 0.5) / S, y - 0.5 + (b + 0.5) / S));
            const Eigen::Vector3d d = Eigen::Vector3d(xy.x(), xy.y(), 1).normalized();
            const double t = d.dot(c);
            if ((c - t * d).squaredNorm() <= r * r) ++hits;
          }
        }
        exact.at<float>(y, x) = static_cast<float>(hits) / (S * S);
      }
    }
    Eigen::Vector2d c1, c2;
    double m1, m2;
    Centroid(img, 0, &c1, &m1);
    Centroid(exact, 0, &c2, &m2);
    EXPECT_LE((c1 - c2).norm(), 1e-3);
    EXPECT_NEAR(m1, m2, 1e-3 * m2);
    // Everything rendered lies inside the box (nothing was clipped by a too small box).
    EXPECT_NEAR(cv::sum(img(*box))[0], m1, 1e-6);
    // And the silhouette is where the model projects the sphere: centre within 0.2 px.
    EXPECT_LE((c1 - *ProjectedCenter(cam, c)).norm(), 0.2);
  }
}

TEST(RenderTest, ClippedAtTheBorderAndNearestWins) {
  const Camera cam = PinholeCamera();
  const RenderOptions opts = CoverageOptions(8);
  // A sphere whose image centre sits on the left border (u = -0.5): half is visible.
  SphereInstance s;
  s.center_in_world = Eigen::Vector3d((-0.5 - 319.5) / 1190.0 * 1200, 0, 1200);
  s.radius_mm = 10;
  cv::Mat img = RenderSpheresFloat(cam, {s}, opts);
  const Ellipse e = SphereEllipse(cam, s.center_in_world, 10);
  EXPECT_NEAR(cv::sum(img)[0], e.area / 2, 0.01 * e.area);

  // Two overlapping spheres: coverage never exceeds 1 (the nearest wins, no double count).
  SphereInstance a, b;
  a.center_in_world = Eigen::Vector3d(0, 0, 1200);
  a.radius_mm = 10;
  b.center_in_world = Eigen::Vector3d(5, 0, 1000);
  b.radius_mm = 10;
  img = RenderSpheresFloat(cam, {a, b}, opts);
  double mx;
  cv::minMaxLoc(img, nullptr, &mx);
  EXPECT_LE(mx, 1.0 + 1e-6);
  // Lit-ball shading tells which one is in front: at b's centre the pixel shows b's
  // normal facing the camera, i.e. the shade of a normal (0, 0, -1).
  RenderOptions lit = opts;
  lit.appearance = Appearance::kLitBall;
  img = RenderSpheresFloat(cam, {a, b}, lit);
  const Eigen::Vector2d pb = *ProjectedCenter(cam, b.center_in_world);
  const double expect = lit.ambient + (1 - lit.ambient) * lit.light_in_cam.normalized().z() * -1;
  EXPECT_NEAR(img.at<float>(std::lround(pb.y()), std::lround(pb.x())), expect, 0.02);
  const SphereVisibility va = ComputeSphereVisibility(cam, {a, b}, 0, {});
  const SphereVisibility vb = ComputeSphereVisibility(cam, {a, b}, 1, {});
  EXPECT_FALSE(va.visible);
  EXPECT_GT(va.occluded_fraction, 0.3);
  EXPECT_TRUE(vb.visible);
}

TEST(RenderTest, OccludersBlockAndAreDark) {
  const Camera cam = PinholeCamera();
  RenderOptions opts;
  SphereInstance s;
  s.center_in_world = Eigen::Vector3d(0, 0, 1200);
  s.radius_mm = 10;
  Occluder box;
  box.shape = Occluder::Shape::kBox;
  box.center_in_world = Eigen::Vector3d(0, 0, 800);
  box.half_extents_mm = Eigen::Vector3d(30, 30, 5);
  box.world_from_box = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  const cv::Mat img = RenderScene(cam, {s}, {box}, opts, nullptr);
  EXPECT_EQ(img.at<uchar>(240, 320), static_cast<uchar>(opts.occluder_grey));
  const SphereVisibility v = ComputeSphereVisibility(cam, {s}, 0, {box});
  EXPECT_TRUE(v.in_front);
  EXPECT_TRUE(v.inside_image);
  EXPECT_DOUBLE_EQ(v.occluded_fraction, 1.0);
  EXPECT_FALSE(v.visible);
  // Without the occluder the sphere is bright in the middle and fully visible.
  const cv::Mat clear = RenderSpheres(cam, {s}, opts, nullptr);
  EXPECT_GT(clear.at<uchar>(240, 320), 220);
  EXPECT_TRUE(ComputeSphereVisibility(cam, {s}, 0, {}).visible);
  // An occluder sphere beside the marker hides part of it only.
  Occluder ball;
  ball.center_in_world = Eigen::Vector3d(12, 0, 1000);
  ball.radius_mm = 5;
  const SphereVisibility partly = ComputeSphereVisibility(cam, {s}, 0, {ball});
  EXPECT_GT(partly.occluded_fraction, 0.0);
  EXPECT_LT(partly.occluded_fraction, 0.5);
}

// Truth: constant velocity parallel to the image plane; the blur is symmetric about the
// frame-time position, so the centroid stays and the streak lengthens by the travel.
TEST(RenderTest, MotionBlurKeepsCentroidAndStretches) {
  const Camera cam = PinholeCamera();
  RenderOptions opts = CoverageOptions(8);
  SphereInstance s;
  s.center_in_world = Eigen::Vector3d(20, -10, 1200);
  s.radius_mm = 10;
  s.velocity_mm_per_s = Eigen::Vector3d(2000, 0, 0);  // 2 m/s
  const cv::Mat still = RenderSpheresFloat(cam, {s}, opts);
  opts.exposure_s = 0.002;  // 4 mm = ~4 px of travel
  const cv::Mat blurred = RenderSpheresFloat(cam, {s}, opts);
  Eigen::Vector2d c0, c1;
  double m0, m1;
  Centroid(still, 0, &c0, &m0);
  Centroid(blurred, 0, &c1, &m1);
  EXPECT_LE((c0 - c1).norm(), 0.02);
  EXPECT_NEAR(m0, m1, 0.01 * m0);  // the mass is conserved
  auto width = [](const cv::Mat& img) {
    cv::Mat row;
    cv::reduce(img, row, 0, cv::REDUCE_MAX);
    return cv::countNonZero(row > 0.01);  // the support: disc width + travel
  };
  const double travel_px = 1190.0 * 4.0 / 1200.0;
  EXPECT_NEAR(width(blurred) - width(still), travel_px, 1.5)
      << width(blurred) << " " << width(still);
}

TEST(RenderTest, NoiseIsDeterministicForASeed) {
  const Camera cam = PinholeCamera();
  RenderOptions opts;
  opts.noise_sigma = 2.0;
  SphereInstance s;
  s.center_in_world = Eigen::Vector3d(0, 0, 1200);
  s.radius_mm = 10;
  std::mt19937_64 r1(42), r2(42), r3(43);
  const cv::Mat a = RenderSpheres(cam, {s}, opts, &r1);
  const cv::Mat b = RenderSpheres(cam, {s}, opts, &r2);
  const cv::Mat c = RenderSpheres(cam, {s}, opts, &r3);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
  // The noise has the asked sigma on the background (a 100x100 empty corner).
  cv::Scalar mean, sd;
  cv::meanStdDev(a(cv::Rect(0, 0, 100, 100)), mean, sd);
  EXPECT_NEAR(mean[0], opts.background, 0.1);
  EXPECT_NEAR(sd[0], 2.0, 0.15);  // rounding to integers adds 1/12 to the variance

  // The noise is Gaussian: on a mid-grey background with sigma 20 (rounding negligible)
  // the moments of 307200 pixels are those of N(128, 400) to within sampling error.
  RenderOptions grey;
  grey.background = 128;
  grey.noise_sigma = 20;
  std::mt19937_64 r4(7);
  const cv::Mat g = RenderSpheres(cam, {}, grey, &r4);
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  const double n = static_cast<double>(g.total());
  for (int y = 0; y < g.rows; ++y) {
    for (int x = 0; x < g.cols; ++x) m1 += g.at<uchar>(y, x) / n;
  }
  for (int y = 0; y < g.rows; ++y) {
    for (int x = 0; x < g.cols; ++x) {
      const double d = g.at<uchar>(y, x) - m1;
      m2 += d * d / n;
      m3 += d * d * d / n;
      m4 += d * d * d * d / n;
    }
  }
  EXPECT_NEAR(m1, 128.0, 0.2);
  EXPECT_NEAR(std::sqrt(m2), 20.0, 0.1);
  EXPECT_NEAR(m3 / std::pow(m2, 1.5), 0.0, 0.03);  // skewness
  EXPECT_NEAR(m4 / (m2 * m2), 3.0, 0.05);          // kurtosis
}

TEST(RenderTest, OptionsValidate) {
  RenderOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.supersamples_per_axis = 0;
  EXPECT_NE(o.Validate().find("supersamples_per_axis"), std::string::npos);
  o = RenderOptions();
  o.noise_sigma = -1;
  EXPECT_NE(o.Validate().find("noise_sigma"), std::string::npos);
}

// Truth: the board's corners projected by the camera; OpenCV's detector must find all
// 49 of them on the rendered image, in order, within 0.1 px after sub-pixel refinement.
TEST(RenderTest, BoardCornersFoundWhereProjected) {
  const Camera cam = OpenCVCamera();
  const ChessboardSpec board;
  const Rigid3d world_from_board(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY()) *
                         Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()) *
                         Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(-70, -60, 700));
  RenderOptions opts;
  opts.background = 90;
  const cv::Mat img = RenderBoard(cam, board, world_from_board, opts, nullptr);
  std::vector<cv::Point2f> corners;
  ASSERT_TRUE(cv::findChessboardCorners(img, cv::Size(7, 7), corners));
  cv::cornerSubPix(img, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
  // OpenCV may return the grid in any of its symmetric orders; match each corner to the
  // nearest projected truth corner.
  double worst = 0;
  for (const cv::Point2f& p : corners) {
    double best = 1e9;
    for (int k = 0; k < board.num_corners(); ++k) {
      const Eigen::Vector2d uv = *cam.ImgFromWorld(world_from_board * board.CornerInBoard(k));
      best = std::min(best, std::hypot(uv.x() - p.x, uv.y() - p.y));
    }
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.1);
  // The mark: a white disc in the black square (0, 0).
  const Eigen::Vector2d mark = *cam.ImgFromWorld(world_from_board * board.MarkInBoard());
  EXPECT_GT(img.at<uchar>(std::lround(mark.y()), std::lround(mark.x())), 200);
}

}  // namespace
}  // namespace ocelli
