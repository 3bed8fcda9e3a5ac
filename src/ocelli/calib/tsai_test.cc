// Tsai's method against Willson's implementation: his data, his logged results.
#include "ocelli/calib/tsai.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace ocelli {
namespace {

const std::string kDir = std::string(OCELLI_TEST_DATA_DIR) + "/tsai-willson-3.0b3/";
constexpr double kDeg = 3.14159265358979323846 / 180;

struct Logged {
  const char* cd;
  double f, kappa1, tx, ty, tz, rx_deg, ry_deg, rz_deg, sx, cx, cy, mean_err_px;
  // The basic calibration (Tz, f, kappa1; C fixed at 258, 204).
  double basic_f, basic_kappa1, basic_tz;
};

// From ccal.log / nccal.log ("full optimization" and "Tz, f, kappa1 optimization").
const Logged kCoplanar = {"cc_cd.dat", 257.133427,  -5.954120e-4, 149.904167,
                          -74.849168,  6283.334305, 20.018933,    5.026203,
                          88.003938,   1.0,         262.156687,   211.703998,
                          0.096750,    220.222296,  -5.393556e-4, 5375.732834};
const Logged kNonCoplanar = {"ncc_cd.dat", 69.974574,   -6.067097e-4, -100.268888,
                             -85.323235,   1999.761873, 29.993684,    1.001943,
                             2.005366,     1.000175,    262.410939,   212.453329,
                             0.079657,     68.168628,   -6.039083e-4, 1946.629897};

TsaiOptions WillsonOptions() {
  TsaiOptions o;
  o.sensor = {0.023, 0.023, 576, 576};  // Photometrics Star I (cc_cpcc.dat)
  o.initial_cx = 258;                   // Willson's initial image centre for this camera
  o.initial_cy = 204;
  return o;
}

class WillsonData : public ::testing::TestWithParam<Logged> {};

// Willson's objective (cc/ncc_full_optimization_error): sum over points of the squared
// undistorted sensor-plane distance, mm^2, for parameters in his cpcc layout.
double WillsonObjective(const ViewCorrespondences& v, const std::vector<double>& m) {
  const double dpx = m[4], dpy = m[5], cx = m[6], cy = m[7], sx = m[8], f = m[9], k = m[10];
  const Eigen::Matrix3d R = WillsonRotation(m[14], m[15], m[16]);
  const Eigen::Vector3d T(m[11], m[12], m[13]);
  double sse = 0;
  for (size_t i = 0; i < v.points.size(); ++i) {
    const Eigen::Vector3d q = R * v.points[i] + T;
    const double xd = dpx * (v.pixels[i].x() - cx) / sx, yd = dpy * (v.pixels[i].y() - cy);
    const double s = 1 + k * (xd * xd + yd * yd);
    sse += std::pow(f * q.x() / q.z() - xd * s, 2) + std::pow(f * q.y() / q.z() - yd * s, 2);
  }
  return sse;
}

std::vector<double> ReadCpcc(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> m;
  double x;
  while (in >> x) m.push_back(x);
  return m;
}

// Ours in Willson's cpcc layout (to evaluate his objective with our parameters).
std::vector<double> AsCpcc(const std::vector<double>& his, const CalibrationResult& r) {
  std::vector<double> ours = his;
  const std::vector<double>& p = r.camera.params;
  ours[6] = p[2];
  ours[7] = p[3];
  ours[8] = p[4];
  ours[9] = p[0];
  ours[10] = p[1];
  const Eigen::Vector3d t = r.cam_from_board[0].translation;
  const Eigen::Vector3d a = WillsonAngles(r.cam_from_board[0].RotationMatrix());
  for (int k = 0; k < 3; ++k) {
    ours[11 + k] = t(k);
    ours[14 + k] = a(k);
  }
  return ours;
}

std::vector<double> HisCpcc(const Logged& L) {
  return ReadCpcc(kDir + (std::string(L.cd) == "cc_cd.dat" ? "cc_cpcc.dat" : "ncc_cpcc.dat"));
}

// Ground truth: Willson's logged full-optimisation result on his data (ccal.log,
// nccal.log), and his cpcc files. The default solver runs his chain of MINPACK stages
// (tsai_willson.h), so it must land where he did: the required bounds, f, kappa1, T, R
// (angles and matrix), sx within 0.1 %, Cx, Cy within 0.05 px, his mean distorted-image
// error; measured far closer (docs/calibration.md).
TEST_P(WillsonData, FullOptimisationMatchesHisLog) {
  const Logged& L = GetParam();
  Result<ViewCorrespondences> v = ReadWillsonCd(kDir + L.cd);
  ASSERT_TRUE(v.ok()) << v.status().message();
  Result<CalibrationResult> r = CalibrateTsai({*v}, 576, 384, WillsonOptions());
  ASSERT_TRUE(r.ok()) << r.status().message();
  const std::vector<double>& p = r->camera.params;
  const Eigen::Vector3d t = r->cam_from_board[0].translation;
  const Eigen::Matrix3d R = r->cam_from_board[0].RotationMatrix();
  const Eigen::Vector3d a = WillsonAngles(R);
  ASSERT_EQ(r->param_stddev.size(), 9u);
  const std::vector<double> his = HisCpcc(L);
  ASSERT_EQ(his.size(), 19u);
  const double sse_his = WillsonObjective(*v, his),
               sse_ours = WillsonObjective(*v, AsCpcc(his, *r));
  std::printf(
      "%s: f %.6f (his %.6f) kappa1 %.7e (his %.7e) T %.6f %.6f %.6f (his %.6f %.6f "
      "%.6f) R %.6f %.6f %.6f deg (his %.6f %.6f %.6f) sx %.6f (his %.6f) C %.6f %.6f "
      "(his %.6f %.6f) mean err %.6f px (his %.6f); objective %.10e mm^2 (his %.10e); "
      "basic f %.6f (his %.6f)\n",
      L.cd, p[0], L.f, p[1], L.kappa1, t.x(), t.y(), t.z(), L.tx, L.ty, L.tz, a.x() / kDeg,
      a.y() / kDeg, a.z() / kDeg, L.rx_deg, L.ry_deg, L.rz_deg, p[4], L.sx, p[2], p[3], L.cx, L.cy,
      r->views[0].mean_px, L.mean_err_px, sse_ours, sse_his, r->initial_params[0], L.basic_f);
  auto rel = [](double x, double ref) { return std::abs(x - ref) / std::abs(ref); };
  EXPECT_LT(rel(p[0], L.f), 1e-3);
  EXPECT_LT(rel(p[1], L.kappa1), 1e-3);
  EXPECT_LT(rel(t.x(), L.tx), 1e-3);
  EXPECT_LT(rel(t.y(), L.ty), 1e-3);
  EXPECT_LT(rel(t.z(), L.tz), 1e-3);
  EXPECT_LT(rel(a.x(), L.rx_deg * kDeg), 1e-3);
  EXPECT_LT(rel(a.y(), L.ry_deg * kDeg), 1e-3);
  EXPECT_LT(rel(a.z(), L.rz_deg * kDeg), 1e-3);
  // The matrix itself against his angles' matrix (his cpcc file: radians).
  EXPECT_LT((R - WillsonRotation(his[14], his[15], his[16])).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(rel(p[4], L.sx), 1e-3);
  EXPECT_LT(std::abs(p[2] - L.cx), 0.05);
  EXPECT_LT(std::abs(p[3] - L.cy), 0.05);
  // His log prints 6 decimals.
  EXPECT_NEAR(r->views[0].mean_px, L.mean_err_px, 2e-6);
  // Same objective value as his end point, to a part in 10^5.
  EXPECT_LT(std::abs(sse_ours - sse_his), 1e-5 * sse_his);
  // The basic calibration (C fixed at 258, 204) is his too.
  EXPECT_LT(rel(r->initial_params[0], L.basic_f), 1e-4);
  EXPECT_LT(rel(r->initial_params[1], L.basic_kappa1), 1e-3);
  // Sensor constants are carried, not estimated.
  EXPECT_EQ(p[5], 0.023);
  EXPECT_EQ(p[8], 576);
}

// With refine, Ceres goes on from his end point to the minimum of his objective: lower
// than his (his lmdif runs stop at ftol = 1e-5 in the long f-Tz valley of these data),
// and the same calibration as far as the data can tell: every parameter within half a
// standard deviation (our covariance) of his.
TEST_P(WillsonData, RefinedGoesOnToTheMinimumOfHisObjective) {
  const Logged& L = GetParam();
  Result<ViewCorrespondences> v = ReadWillsonCd(kDir + L.cd);
  ASSERT_TRUE(v.ok()) << v.status().message();
  TsaiOptions o = WillsonOptions();
  o.refine = true;
  Result<CalibrationResult> r = CalibrateTsai({*v}, 576, 384, o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  // The Ceres solver alone, from the two linear stages, finds the same minimum.
  TsaiOptions oc = WillsonOptions();
  oc.solver = TsaiSolver::kCeres;
  Result<CalibrationResult> rc = CalibrateTsai({*v}, 576, 384, oc);
  ASSERT_TRUE(rc.ok()) << rc.status().message();
  const std::vector<double> his = HisCpcc(L);
  const double sse_his = WillsonObjective(*v, his);
  const double sse_ref = WillsonObjective(*v, AsCpcc(his, *r));
  const double sse_ceres = WillsonObjective(*v, AsCpcc(his, *rc));
  const std::vector<double>& p = r->camera.params;
  const std::vector<double>& sd = r->param_stddev;
  std::printf(
      "%s refined: f %.6f (his %.6f, sd %.3g) C %.6f %.6f (his %.6f %.6f, sd %.3g %.3g) "
      "objective %.10e (his %.10e, ceres alone %.10e)\n",
      L.cd, p[0], L.f, sd[0], p[2], p[3], L.cx, L.cy, sd[2], sd[3], sse_ref, sse_his, sse_ceres);
  EXPECT_LE(sse_ref, sse_his);
  EXPECT_NEAR(sse_ceres, sse_ref, 1e-9 * sse_ref);
  EXPECT_NEAR(rc->camera.params[0], p[0], 1e-4 * p[0]);
  EXPECT_LT(std::abs(p[0] - L.f), 0.5 * sd[0]);
  EXPECT_LT(std::abs(p[1] - L.kappa1), 0.5 * sd[1]);
  EXPECT_LT(std::abs(p[2] - L.cx), 0.5 * sd[2]);
  EXPECT_LT(std::abs(p[3] - L.cy), 0.5 * sd[3]);
  if (sd[4] > 0) {
    EXPECT_LT(std::abs(p[4] - L.sx), 0.5 * sd[4]);
  } else {
    EXPECT_EQ(p[4], L.sx);  // coplanar: fixed, as Willson does
  }
  EXPECT_NEAR(r->views[0].mean_px, L.mean_err_px, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Logs, WillsonData, ::testing::Values(kCoplanar, kNonCoplanar));

TEST(Tsai, CoplanarFixesSx) {
  Result<ViewCorrespondences> v = ReadWillsonCd(kDir + "cc_cd.dat");
  ASSERT_TRUE(v.ok());
  TsaiOptions o = WillsonOptions();
  o.coplanar_sx = 1.0;
  Result<CalibrationResult> r = CalibrateTsai({*v}, 576, 384, o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->camera.params[4], 1.0);
  ASSERT_EQ(r->param_stddev.size(), 9u);
  EXPECT_EQ(r->param_stddev[4], 0.0);
}

TEST(Tsai, BadInputIsAnError) {
  Result<ViewCorrespondences> v = ReadWillsonCd(kDir + "ncc_cd.dat");
  ASSERT_TRUE(v.ok());
  // A tilted plane not on z = 0.
  ViewCorrespondences tilted = *v;
  for (auto& p : tilted.points) p.z() = 0.1 * p.x() + 5;
  EXPECT_EQ(CalibrateTsai({tilted}, 576, 384, WillsonOptions()).status().code(),
            StatusCode::kInvalidArgument);
  // Too few points.
  ViewCorrespondences few = *v;
  few.points.resize(5);
  few.pixels.resize(5);
  EXPECT_EQ(CalibrateTsai({few}, 576, 384, WillsonOptions()).status().code(),
            StatusCode::kInvalidArgument);
  TsaiOptions bad = WillsonOptions();
  bad.sensor.dx_mm = 0;
  EXPECT_EQ(CalibrateTsai({*v}, 576, 384, bad).status().code(), StatusCode::kInvalidArgument);
}

TEST(WillsonReaders, ReadErrorsNameFileAndLine) {
  const std::string path = ::testing::TempDir() + "/bad_cd.dat";
  std::ofstream(path) << "1 2 3 4 5\n1 2 3 4\n";
  Result<ViewCorrespondences> v = ReadWillsonCd(path);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.status().message().find("bad_cd.dat:2"), std::string::npos) << v.status().message();
}

}  // namespace
}  // namespace ocelli
