// Camera models: round trips, agreement with OpenCV, autodiff Jacobians, and Willson's
// Tsai conventions pinned by his own logged errors.
#include "ocelli/camera/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ocelli/camera/camera_models.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

constexpr double kPi = 3.14159265358979323846;

// One realistic parameter set per model (640x480-ish cameras, noticeable distortion).
Camera MakeCamera(CameraModelId id) {
  Camera cam;
  cam.model_id = id;
  cam.width = 640;
  cam.height = 480;
  switch (id) {
    case CameraModelId::kPinhole:
      cam.params = {1190.0, 1185.0, 321.5, 238.25};
      break;
    case CameraModelId::kZhang:
    case CameraModelId::kZhangInverse:
      // Zhang's published camera (his Calib.txt), with skew.
      cam.params = {832.5, 832.53, 0.204494, 303.959, 206.585, -0.228601, 0.190353};
      break;
    case CameraModelId::kOpenCV:
      // OpenCV's left_intrinsics.yml for the left*.jpg views.
      cam.params = {535.915733962, 535.915733962, 342.283154733, 235.570829098, -0.266372609,
                    -0.038588899,  0.001783195,   -0.000281221,  0.238391531};
      break;
    case CameraModelId::kTsai:
      // Willson's Photometrics Star I, non-coplanar full optimisation (ncc_cpcc.dat).
      cam.params = {69.974574039, -6.0670974902e-04,
                    262.41093943, 212.45332863,
                    1.0001750178, 0.023,
                    0.023,        576,
                    576};
      cam.width = 576;
      cam.height = 384;
      break;
  }
  return cam;
}

const std::vector<CameraModelId> kAllModels = {CameraModelId::kPinhole, CameraModelId::kZhang,
                                               CameraModelId::kZhangInverse, CameraModelId::kOpenCV,
                                               CameraModelId::kTsai};

// Pixel -> ray -> pixel over a grid covering the whole image (corners included, where
// distortion is strongest): the unprojection must invert the projection to 1e-10 px.
TEST(CameraModels, ImgCamImgRoundTripEveryModel) {
  for (CameraModelId id : kAllModels) {
    const Camera cam = MakeCamera(id);
    double worst = 0;
    for (double v = -0.5; v <= cam.height - 0.5; v += cam.height / 12.0) {
      for (double u = -0.5; u <= cam.width - 0.5; u += cam.width / 16.0) {
        const Eigen::Vector2d xy = cam.CamFromImg({u, v});
        const Eigen::Vector2d uv = cam.ImgFromCam({xy.x(), xy.y(), 1.0});
        worst = std::max(worst, (uv - Eigen::Vector2d(u, v)).norm());
      }
    }
    EXPECT_LT(worst, 1e-10) << CameraModelName(id);
  }
}

// Camera point -> pixel -> ray: the ray must be the point's direction. Measured in pixels
// (ray error times the focal length) so the tolerance means the same for every model.
TEST(CameraModels, CamImgCamRoundTripEveryModel) {
  std::mt19937 rng(7);
  for (CameraModelId id : kAllModels) {
    const Camera cam = MakeCamera(id);
    const double f = cam.CalibrationMatrix()(0, 0);
    std::uniform_real_distribution<double> ux(-0.5, cam.width - 0.5), uy(-0.5, cam.height - 0.5);
    std::uniform_real_distribution<double> depth(100.0, 5000.0);
    double worst = 0;
    for (int k = 0; k < 500; ++k) {
      // Points whose image lies inside the frame: take a pixel, its ray, a random depth.
      const Eigen::Vector2d ray = cam.CamFromImg({ux(rng), uy(rng)});
      const double z = depth(rng);
      const Eigen::Vector3d p(ray.x() * z, ray.y() * z, z);
      const Eigen::Vector2d back = cam.CamFromImg(cam.ImgFromCam(p));
      worst = std::max(worst, f * (back - ray).norm());
    }
    EXPECT_LT(worst, 1e-10) << CameraModelName(id);
  }
}

// The opencv model is OpenCV's: cv::projectPoints on the same points, to 1e-6 px.
TEST(CameraModels, OpenCVModelAgreesWithProjectPoints) {
  const Camera cam = MakeCamera(CameraModelId::kOpenCV);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-0.7, 0.7), depth(200.0, 3000.0);
  std::vector<cv::Point3d> pts;
  for (int k = 0; k < 400; ++k) {
    const double z = depth(rng);
    const Eigen::Vector2d d = DrawVector2(xy, rng);
    pts.emplace_back(d.x() * z, d.y() * z * 0.75, z);
  }
  // A non-trivial pose so OpenCV's rotation path is exercised too.
  const cv::Vec3d rvec(0.1, -0.2, 0.05), tvec(10.0, -20.0, 30.0);
  const cv::Matx33d K(cam.params[0], 0, cam.params[2], 0, cam.params[1], cam.params[3], 0, 0, 1);
  const std::vector<double> dist = {cam.params[4], cam.params[5], cam.params[6], cam.params[7],
                                    cam.params[8]};
  std::vector<cv::Point2d> proj;
  cv::projectPoints(pts, rvec, tvec, K, dist, proj);
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  double worst = 0;
  for (size_t k = 0; k < pts.size(); ++k) {
    const cv::Point3d pc = R * pts[k] + cv::Point3d(tvec);
    if (pc.z <= 0) continue;
    const Eigen::Vector2d uv = cam.ImgFromCam({pc.x, pc.y, pc.z});
    worst = std::max(worst, std::hypot(uv.x() - proj[k].x, uv.y() - proj[k].y));
  }
  EXPECT_LT(worst, 1e-6);
}

// The autodiff Jacobian d(u,v)/d(p_in_world) agrees with central finite differences.
TEST(CameraModels, AutodiffJacobianMatchesFiniteDifferences) {
  for (CameraModelId id : kAllModels) {
    Camera cam = MakeCamera(id);
    cam.cam_from_world =
        Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
                Eigen::Vector3d(15, -40, 900));
    const Eigen::Vector3d p(120.0, -80.0, 200.0);
    const Eigen::Matrix<double, 2, 3> J = cam.ImgFromWorldJacobian(p);
    const double h = 1e-4;  // mm; central differences: error ~ h^2 * third derivative
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dp = Eigen::Vector3d::Zero();
      dp[k] = h;
      const Eigen::Vector2d fd = (*cam.ImgFromWorld(p + dp) - *cam.ImgFromWorld(p - dp)) / (2 * h);
      EXPECT_NEAR(J(0, k), fd.x(), 1e-6 * (1 + std::abs(fd.x()))) << CameraModelName(id);
      EXPECT_NEAR(J(1, k), fd.y(), 1e-6 * (1 + std::abs(fd.y()))) << CameraModelName(id);
    }
  }
}

// The modified radial model is the same polynomial applied in the other direction.
TEST(CameraModels, ZhangInverseIsTheOtherDirection) {
  const Camera fwd = MakeCamera(CameraModelId::kZhang);
  const Camera inv = MakeCamera(CameraModelId::kZhangInverse);
  // zhang_inverse's CamFromImg is closed form: ideal = distorted * (1 + k1 rd^2 + k2 rd^4),
  // and zhang's ImgFromCam is distorted = ideal * (1 + k1 r^2 + k2 r^4).
  const double u = 600, v = 30;
  const double yd = (v - 206.585) / 832.53, xd = (u - 303.959 - 0.204494 * yd) / 832.5;
  const double rd2 = xd * xd + yd * yd, s = 1 - 0.228601 * rd2 + 0.190353 * rd2 * rd2;
  const Eigen::Vector2d xy = inv.CamFromImg({u, v});
  EXPECT_NEAR(xy.x(), xd * s, 1e-15);
  EXPECT_NEAR(xy.y(), yd * s, 1e-15);
  // The two models differ (so the choice matters) by pixels near the corner.
  EXPECT_GT((fwd.ImgFromCam({xy.x(), xy.y(), 1}) - Eigen::Vector2d(u, v)).norm(), 1.0);
}

// ---- Willson's Tsai implementation (tsai-3.0b3) --------------------------------------

struct WillsonPoint {
  double xw, yw, zw, xf, yf;
};

std::vector<WillsonPoint> ReadWillsonCd(const std::string& path) {
  std::ifstream in(path);
  std::vector<WillsonPoint> pts;
  WillsonPoint p;
  while (in >> p.xw >> p.yw >> p.zw >> p.xf >> p.yf) pts.push_back(p);
  return pts;
}

// cpcc.dat: Ncx Nfx dx dy dpx dpy Cx Cy sx f kappa1 Tx Ty Tz Rx Ry Rz p1 p2.
std::vector<double> ReadWillsonCpcc(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

// Willson's rotation from (Rx, Ry, Rz): R = Rz(Rz) * Ry(Ry) * Rx(Rx), p_cam = R p_w + T.
Eigen::Matrix3d WillsonRotation(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

struct TsaiCase {
  const char* cd;
  const char* cpcc;
  double logged_mean_px;  // "distorted image plane error: mean" of the full optimisation
  double logged_r[9];     // the R printed in the same log section (6 decimals)
};

class WillsonTsai : public ::testing::TestWithParam<TsaiCase> {};

// With his full-optimisation parameters, our TsaiModel must give his logged mean
// distorted-image error on his data to 1e-4 px; that fixes our reading of his angles
// (radians, composed Rz Ry Rx), his axes, units (mm, 1/mm^2) and the pixel frame of Cx, Cy.
TEST_P(WillsonTsai, ReproducesLoggedMeanDistortedImageError) {
  const TsaiCase& c = GetParam();
  const std::string dir = std::string(OCELLI_TEST_DATA_DIR) + "/tsai-willson-3.0b3/";
  const std::vector<WillsonPoint> pts = ReadWillsonCd(dir + c.cd);
  const std::vector<double> m = ReadWillsonCpcc(dir + c.cpcc);
  ASSERT_GE(pts.size(), 100u);
  ASSERT_EQ(m.size(), 19u);
  const double ncx = m[0], nfx = m[1], dx = m[2], dy = m[3];
  Camera cam;
  cam.model_id = CameraModelId::kTsai;
  cam.width = 576;
  cam.height = 384;
  // Our layout: f_mm, kappa1, cx, cy, sx, dx_mm, dy_mm, ncx, nfx.
  cam.params = {m[9], m[10], m[6], m[7], m[8], dx, dy, ncx, nfx};
  const Eigen::Matrix3d R = WillsonRotation(m[14], m[15], m[16]);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(R(k / 3, k % 3), c.logged_r[k], 1e-6);
  cam.cam_from_world = Rigid3d(R, Eigen::Vector3d(m[11], m[12], m[13]));
  ASSERT_EQ(cam.Validate(), "");
  double sum = 0;
  for (const WillsonPoint& p : pts) {
    const Eigen::Vector2d uv = *cam.ImgFromWorld({p.xw, p.yw, p.zw});
    sum += std::hypot(uv.x() - p.xf, uv.y() - p.yf);
  }
  std::printf("%s: mean distorted-image error %.6f px (Willson's log %.6f)\n", c.cd,
              sum / pts.size(), c.logged_mean_px);
  EXPECT_NEAR(sum / pts.size(), c.logged_mean_px, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(
    Logs, WillsonTsai,
    ::testing::Values(TsaiCase{"cc_cd.dat",
                               "cc_cpcc.dat",
                               0.096750,
                               {0.034697, -0.937965, 0.344990, 0.995550, 0.062700, 0.070344,
                                -0.087611, 0.341014, 0.935967}},
                      TsaiCase{"ncc_cd.dat",
                               "ncc_cpcc.dat",
                               0.079657,
                               {0.999235, -0.021571, 0.032628, 0.034988, 0.865856, -0.499068,
                                -0.017486, 0.499828, 0.865948}}));

// Willson's ground-truth angles (degrees in the log) give his printed ground-truth R.
TEST(WillsonTsaiConventions, GroundTruthAnglesGiveLoggedRotation) {
  const double d = kPi / 180;
  const Eigen::Matrix3d R = WillsonRotation(20 * d, 5 * d, 88 * d);
  const double logged[9] = {0.034767, -0.938080, 0.344670, 0.995588, 0.062586,
                            0.069913, -0.087156, 0.340719, 0.936117};
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(R(k / 3, k % 3), logged[k], 1e-6);
}

TEST(Camera, ValidateRejectsBadParameters) {
  Camera cam = MakeCamera(CameraModelId::kOpenCV);
  EXPECT_EQ(cam.Validate(), "");
  cam.params.pop_back();
  EXPECT_NE(cam.Validate(), "");
  cam = MakeCamera(CameraModelId::kOpenCV);
  cam.params[0] = std::nan("");
  EXPECT_NE(cam.Validate(), "");
  cam = MakeCamera(CameraModelId::kPinhole);
  cam.params[1] = -5;
  EXPECT_NE(cam.Validate(), "");
}

TEST(Camera, WorldRayPassesThroughThePoint) {
  Camera cam = MakeCamera(CameraModelId::kZhang);
  cam.cam_from_world = LookAt({1000, -200, 300}, {0, 0, 0}, {0, 0, 1});
  const Eigen::Vector3d p(30, 40, -20);
  const Ray3d ray = cam.WorldRayFromImg(*cam.ImgFromWorld(p));
  const Eigen::Vector3d to_p = p - ray.origin;
  EXPECT_LT((to_p - to_p.dot(ray.direction) * ray.direction).norm(), 1e-9);
  EXPECT_GT(to_p.dot(ray.direction), 0);
}

}  // namespace
}  // namespace ocelli
