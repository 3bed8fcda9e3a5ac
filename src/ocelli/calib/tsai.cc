#include "ocelli/calib/tsai.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>

#include "ocelli/calib/tsai_willson.h"
#include "ocelli/camera/camera_models.h"
#include "ocelli/util/check.h"

namespace ocelli {

std::string TsaiSensor::Validate() const {
  if (!(dx_mm > 0) || !(dy_mm > 0) || !(ncx > 0) || !(nfx > 0)) {
    return "sensor constants dx, dy, Ncx, Nfx must be positive";
  }
  return "";
}

std::string TsaiOptions::Validate() const {
  if (std::string e = sensor.Validate(); !e.empty()) return e;
  if (!(coplanar_sx > 0)) return "coplanar_sx must be positive";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

Eigen::Matrix3d WillsonRotation(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d WillsonAngles(const Eigen::Matrix3d& R) {
  // r7 = -sin(Ry), r8 = cos(Ry) sin(Rx), r9 = cos(Rx) cos(Ry), r4 = cos(Ry) sin(Rz),
  // r1 = cos(Ry) cos(Rz).
  const double rz = std::atan2(R(1, 0), R(0, 0));
  const double ry = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  const double rx = std::atan2(R(2, 1), R(2, 2));
  return {rx, ry, rz};
}

namespace {

// Intrinsic block of the optimisation: f, kappa1, cx, cy, sx (TsaiModel's first five).
constexpr int kIntr = 5;

// Willson's objective (cc_full_optimization_error, ncc_full_optimization_error): the
// undistorted sensor-plane distance, mm.
struct UndistortedSensorCost {
  UndistortedSensorCost(const Eigen::Vector3d& p, const Eigen::Vector2d& uv, double dpx, double dpy)
      : p_(p), uv_(uv), dpx_(dpx), dpy_(dpy) {}
  template <typename T>
  bool operator()(const T* in, const T* aa, const T* t, T* r) const {
    const T p[3] = {T(p_.x()), T(p_.y()), T(p_.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(aa, p, q);
    for (int k = 0; k < 3; ++k) q[k] += t[k];
    const T xu1 = in[0] * q[0] / q[2], yu1 = in[0] * q[1] / q[2];
    const T xd = T(dpx_) * (T(uv_.x()) - in[2]) / in[4];
    const T yd = T(dpy_) * (T(uv_.y()) - in[3]);
    const T s = T(1) + in[1] * (xd * xd + yd * yd);
    r[0] = xu1 - xd * s;
    r[1] = yu1 - yd * s;
    return true;
  }
  Eigen::Vector3d p_;
  Eigen::Vector2d uv_;
  double dpx_, dpy_;
};

// Reprojection error in the captured image, pixels, through TsaiModel::ImgFromCam.
struct DistortedImageCost {
  DistortedImageCost(const Eigen::Vector3d& p, const Eigen::Vector2d& uv, const TsaiSensor& s)
      : p_(p), uv_(uv), s_(s) {}
  template <typename T>
  bool operator()(const T* in, const T* aa, const T* t, T* r) const {
    const T p[3] = {T(p_.x()), T(p_.y()), T(p_.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(aa, p, q);
    for (int k = 0; k < 3; ++k) q[k] += t[k];
    const T params[9] = {in[0],       in[1],       in[2],     in[3],    in[4],
                         T(s_.dx_mm), T(s_.dy_mm), T(s_.ncx), T(s_.nfx)};
    T u, v;
    TsaiModel::ImgFromCam(params, q[0], q[1], q[2], &u, &v);
    r[0] = u - T(uv_.x());
    r[1] = v - T(uv_.y());
    return true;
  }
  Eigen::Vector3d p_;
  Eigen::Vector2d uv_;
  TsaiSensor s_;
};

struct Pose {
  std::array<double, 3> aa{};
  std::array<double, 3> t{};
  Rigid3d ToRigid() const {
    double Rm[9];
    ceres::AngleAxisToRotationMatrix(aa.data(), ceres::ColumnMajorAdapter3x3(Rm));
    return Rigid3d(Eigen::Matrix3d(Eigen::Map<const Eigen::Matrix3d>(Rm)),
                   Eigen::Vector3d(t[0], t[1], t[2]));
  }
  static Pose FromRt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    Pose p;
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), p.aa.data());
    for (int k = 0; k < 3; ++k) p.t[k] = t(k);
    return p;
  }
};

// Willson's solve_RPY_transform + apply_RPY_transform: roll-pitch-yaw angles read from
// the (nearly orthonormal) stage-1 matrix, the rotation rebuilt from them. Not the
// nearest rotation (SVD), but what his basic calibration uses, so we follow it.
Eigen::Matrix3d WillsonOrthonormalise(const Eigen::Matrix3d& M) {
  const double rz = std::atan2(M(1, 0), M(0, 0));
  const double sg = std::sin(rz), cg = std::cos(rz);
  const double ry = std::atan2(-M(2, 0), M(0, 0) * cg + M(1, 0) * sg);
  const double rx = std::atan2(M(0, 2) * sg - M(1, 2) * cg, M(1, 1) * cg - M(0, 1) * sg);
  return WillsonRotation(rx, ry, rz);
}

// f and Tz ignoring distortion (Tsai eq. 15 / Willson's *_compute_approximate_f_and_Tz):
// [y_i, -Yd_i] (f, Tz)^T = w_i Yd_i.
Eigen::Vector2d ApproximateFAndTz(const ViewCorrespondences& v, const std::vector<double>& yd,
                                  const Eigen::Matrix3d& R, double ty) {
  const int n = static_cast<int>(v.points.size());
  Eigen::MatrixXd M(n, 2);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = v.points[i];
    const double y = R.row(1).dot(p) + ty, w = R.row(2).dot(p);
    M.row(i) << y, -yd[i];
    b(i) = w * yd[i];
  }
  return M.colPivHouseholderQr().solve(b);
}

struct Stage1 {
  Eigen::Matrix3d R;
  Eigen::Vector3d T;
  double f = 0, sx = 1;
};

// Tsai's radial alignment stage with the image centre (cx, cy) fixed.
Result<Stage1> RadialAlignment(const ViewCorrespondences& v, bool coplanar, double cx, double cy,
                               double sx0, const TsaiSensor& sensor) {
  const int n = static_cast<int>(v.points.size());
  std::vector<double> xd(n), yd(n);
  int far = 0;
  for (int i = 0; i < n; ++i) {
    xd[i] = sensor.dpx() * (v.pixels[i].x() - cx) / (coplanar ? sx0 : 1.0);
    yd[i] = sensor.dpy() * (v.pixels[i].y() - cy);
    if (xd[i] * xd[i] + yd[i] * yd[i] > xd[far] * xd[far] + yd[far] * yd[far]) far = i;
  }
  const int m = coplanar ? 5 : 7;
  Eigen::MatrixXd M(n, m);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = v.points[i];
    if (coplanar) {
      M.row(i) << yd[i] * p.x(), yd[i] * p.y(), yd[i], -xd[i] * p.x(), -xd[i] * p.y();
    } else {
      M.row(i) << yd[i] * p.x(), yd[i] * p.y(), yd[i] * p.z(), yd[i], -xd[i] * p.x(),
          -xd[i] * p.y(), -xd[i] * p.z();
    }
    b(i) = xd[i];
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeThinU | Eigen::ComputeThinV);
  if (svd.singularValues()(m - 1) < 1e-12 * svd.singularValues()(0)) {
    return Status::Degenerate(
        "tsai: the radial alignment system is singular (too few or "
        "degenerate points)");
  }
  const Eigen::VectorXd U = svd.solve(b);
  Stage1 s;
  double ty, r[9] = {0}, tx;
  auto fill = [&](double ty_signed) {
    if (coplanar) {
      r[0] = U(0) * ty_signed;
      r[1] = U(1) * ty_signed;
      tx = U(2) * ty_signed;
      r[3] = U(3) * ty_signed;
      r[4] = U(4) * ty_signed;
    } else {
      r[0] = U(0) * ty_signed / s.sx;
      r[1] = U(1) * ty_signed / s.sx;
      r[2] = U(2) * ty_signed / s.sx;
      tx = U(3) * ty_signed / s.sx;
      r[3] = U(4) * ty_signed;
      r[4] = U(5) * ty_signed;
      r[5] = U(6) * ty_signed;
    }
  };
  if (coplanar) {
    // Tsai eq. (9): Ty^2 from the 2x2 matrix C = [U1 U2; U4 U5].
    const double u1 = U(0), u2 = U(1), u4 = U(3), u5 = U(4);
    const double sr = u1 * u1 + u2 * u2 + u4 * u4 + u5 * u5;
    const double det = u1 * u5 - u4 * u2;
    double ty2;
    if (std::abs(det) > 1e-12 * sr) {
      ty2 = (sr - std::sqrt(std::max(0.0, sr * sr - 4 * det * det))) / (2 * det * det);
    } else {
      ty2 = 1.0 /
            std::max({u1 * u1 + u2 * u2, u4 * u4 + u5 * u5, u1 * u1 + u4 * u4, u2 * u2 + u5 * u5});
    }
    ty = std::sqrt(ty2);
    s.sx = sx0;
  } else {
    ty = 1.0 / std::sqrt(U(4) * U(4) + U(5) * U(5) + U(6) * U(6));
    s.sx = std::sqrt(U(0) * U(0) + U(1) * U(1) + U(2) * U(2)) * ty;
  }
  if (!std::isfinite(ty) || ty <= 0) return Status::Degenerate("tsai: no solution for Ty");
  // Sign of Ty: the far point's camera x, y must have the signs of its Xd, Yd.
  fill(ty);
  {
    const Eigen::Vector3d& p = v.points[far];
    const double x = r[0] * p.x() + r[1] * p.y() + r[2] * p.z() + tx;
    const double y = r[3] * p.x() + r[4] * p.y() + r[5] * p.z() + ty;
    if ((x < 0) != (xd[far] < 0) || (y < 0) != (yd[far] < 0)) {
      ty = -ty;
      fill(ty);
    }
  }
  if (coplanar) {
    r[2] = std::sqrt(std::max(0.0, 1 - r[0] * r[0] - r[1] * r[1]));
    r[5] = std::sqrt(std::max(0.0, 1 - r[3] * r[3] - r[4] * r[4]));
    if (r[0] * r[3] + r[1] * r[4] >= 0) r[5] = -r[5];
  }
  auto build = [&]() {
    Eigen::Matrix3d R;
    const Eigen::Vector3d a(r[0], r[1], r[2]), c(r[3], r[4], r[5]);
    R.row(0) = a;
    R.row(1) = c;
    R.row(2) = a.cross(c);
    return WillsonOrthonormalise(R);
  };
  Eigen::Matrix3d R = build();
  Eigen::Vector2d fz = ApproximateFAndTz(v, yd, R, ty);
  if (coplanar && fz(0) < 0) {
    // The other root of r3 (Tsai sec. III-B): flip r3, r6 (and so r7, r8).
    r[2] = -r[2];
    r[5] = -r[5];
    R = build();
    fz = ApproximateFAndTz(v, yd, R, ty);
  }
  if (!(fz(0) > 0) || !(fz(1) > 0)) {
    return Status::Degenerate("tsai: stage 1 gives f = " + std::to_string(fz(0)) +
                              " mm, Tz = " + std::to_string(fz(1)) +
                              " (is the target in front of the camera, the image centre right?)");
  }
  s.R = R;
  s.T = Eigen::Vector3d(tx, ty, fz(1));
  s.f = fz(0);
  return s;
}

ceres::CostFunction* MakeCost(TsaiObjective obj, const Eigen::Vector3d& p,
                              const Eigen::Vector2d& uv, const TsaiSensor& s) {
  if (obj == TsaiObjective::kUndistortedSensor) {
    return new ceres::AutoDiffCostFunction<UndistortedSensorCost, 2, kIntr, 3, 3>(
        new UndistortedSensorCost(p, uv, s.dpx(), s.dpy()));
  }
  return new ceres::AutoDiffCostFunction<DistortedImageCost, 2, kIntr, 3, 3>(
      new DistortedImageCost(p, uv, s));
}

struct Solved {
  double final_cost = 0;
  int residuals = 0;
  int iterations = 0;
  bool ok = false;
  std::string message;
};

// One Levenberg-Marquardt run. fixed_intr: indices of the intrinsic block held constant;
// basic: Willson's 3-parameter stage (R, Tx, Ty of view 0 fixed too).
Solved Optimise(const std::vector<ViewCorrespondences>& views, const TsaiOptions& options,
                double* intr, std::vector<Pose>* poses, const std::vector<int>& fixed_intr,
                bool basic, ceres::Problem* keep = nullptr) {
  ceres::Problem local;
  ceres::Problem& problem = keep ? *keep : local;
  Solved out;
  for (size_t i = 0; i < views.size(); ++i) {
    for (size_t k = 0; k < views[i].points.size(); ++k) {
      problem.AddResidualBlock(
          MakeCost(options.objective, views[i].points[k], views[i].pixels[k], options.sensor),
          nullptr, intr, (*poses)[i].aa.data(), (*poses)[i].t.data());
      out.residuals += 2;
    }
  }
  if (!fixed_intr.empty()) problem.SetManifold(intr, new ceres::SubsetManifold(kIntr, fixed_intr));
  if (basic) {
    for (Pose& p : *poses) {
      problem.SetParameterBlockConstant(p.aa.data());
      problem.SetManifold(p.t.data(), new ceres::SubsetManifold(3, {0, 1}));
    }
  }
  ceres::Solver::Options opts;
  opts.linear_solver_type = ceres::DENSE_SCHUR;
  opts.max_num_iterations = options.max_iterations;
  opts.function_tolerance = options.function_tolerance;
  opts.gradient_tolerance = 1e-16;
  opts.parameter_tolerance = std::max(1e-16, options.function_tolerance * 1e-2);
  ceres::Solver::Summary summary;
  ceres::Solve(opts, &problem, &summary);
  out.ok = summary.IsSolutionUsable();
  out.message = summary.message;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  return out;
}

bool IsZero(double z) { return std::abs(z) < 1e-12; }

}  // namespace

Result<CalibrationResult> CalibrateTsai(const std::vector<ViewCorrespondences>& views,
                                        int image_width, int image_height,
                                        const TsaiOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return Status::InvalidArgument("tsai options: " + e);
  }
  if (image_width <= 0 || image_height <= 0) {
    return Status::InvalidArgument("image size must be positive");
  }
  if (views.empty()) return Status::Degenerate("tsai: no views");
  // Coplanar iff every point has z = 0.
  bool coplanar = true;
  for (const auto& v : views) {
    if (v.points.size() != v.pixels.size()) {
      return Status::InvalidArgument(v.name + ": points and pixels differ in number");
    }
    for (const auto& p : v.points) coplanar = coplanar && IsZero(p.z());
  }
  const ViewCorrespondences& v0 = views[0];
  const int min_points = coplanar ? 6 : 8;
  for (const auto& v : views) {
    if (static_cast<int>(v.points.size()) < min_points) {
      return Status::InvalidArgument(v.name + ": Tsai needs >= " + std::to_string(min_points) +
                                     " points, got " + std::to_string(v.points.size()));
    }
  }
  if (!coplanar) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : v0.points) c += p;
    c /= static_cast<double>(v0.points.size());
    Eigen::MatrixXd A(v0.points.size(), 3);
    for (size_t i = 0; i < v0.points.size(); ++i) A.row(i) = (v0.points[i] - c).transpose();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
    if (svd.singularValues()(2) < 1e-9 * svd.singularValues()(0)) {
      return Status::InvalidArgument(v0.name +
                                     ": points are coplanar but not on z = 0 (Tsai's coplanar "
                                     "method needs the plane z = 0)");
    }
    if (views.size() > 1) {
      return Status::InvalidArgument("tsai: non-coplanar calibration takes one view, got " +
                                     std::to_string(views.size()));
    }
  }
  const double cx0 = std::isnan(options.initial_cx) ? (image_width - 1) / 2.0 : options.initial_cx;
  const double cy0 = std::isnan(options.initial_cy) ? (image_height - 1) / 2.0 : options.initial_cy;

  CalibrationResult result;
  result.method = "tsai";
  result.camera.model_id = CameraModelId::kTsai;
  result.camera.width = image_width;
  result.camera.height = image_height;
  auto camera_params = [&](const double* in) {
    return std::vector<double>{in[0],
                               in[1],
                               in[2],
                               in[3],
                               in[4],
                               options.sensor.dx_mm,
                               options.sensor.dy_mm,
                               options.sensor.ncx,
                               options.sensor.nfx};
  };
  double intr[kIntr];
  std::vector<Pose> poses;
  // Willson's own chain of stages where it applies (one view, his objective).
  const bool willson = options.solver == TsaiSolver::kWillson && views.size() == 1 &&
                       options.objective == TsaiObjective::kUndistortedSensor;
  if (willson) {
    Result<WillsonTsaiResult> w =
        CalibrateTsaiWillson(v0, coplanar, options.sensor, cx0, cy0,
                             coplanar ? options.coplanar_sx : 1.0, options.full_optimization);
    if (!w.ok()) return w.status();
    const double basic[kIntr] = {w->basic_f, w->basic_kappa1, cx0, cy0, w->basic_sx};
    result.initial_params = camera_params(basic);
    const double fin[kIntr] = {w->f, w->kappa1, w->cx, w->cy, w->sx};
    std::copy(fin, fin + kIntr, intr);
    poses = {Pose::FromRt(w->R, w->T)};
    for (int n : w->lmdif_evaluations) result.iterations += n;
  } else {
    // Stage 1 on view 0.
    Result<Stage1> s1 =
        RadialAlignment(v0, coplanar, cx0, cy0, options.coplanar_sx, options.sensor);
    if (!s1.ok()) return Status::Degenerate(v0.name + ": " + s1.status().message());
    const double start[kIntr] = {s1->f, 0.0, cx0, cy0, s1->sx};
    std::copy(start, start + kIntr, intr);
    poses = {Pose::FromRt(s1->R, s1->T)};
    // Stage 2: f, Tz, kappa1 (Willson's basic calibration), view 0 only.
    std::vector<Pose> p0 = {poses[0]};
    Solved s = Optimise({v0}, options, intr, &p0, {2, 3, 4}, /*basic=*/true);
    if (!s.ok) return Status::Degenerate("tsai: basic calibration failed: " + s.message);
    poses[0] = p0[0];
    result.initial_params = camera_params(intr);
  }

  // Other views: pose by PnP on the undistorted rays of the current intrinsics.
  for (size_t i = 1; i < views.size(); ++i) {
    const std::vector<double> cp = camera_params(intr);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t k = 0; k < views[i].points.size(); ++k) {
      double x, y;
      TsaiModel::CamFromImg(cp.data(), views[i].pixels[k].x(), views[i].pixels[k].y(), &x, &y);
      obj.emplace_back(views[i].points[k].x(), views[i].points[k].y(), views[i].points[k].z());
      img.emplace_back(x, y);
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                      cv::SOLVEPNP_IPPE)) {
      return Status::Degenerate(views[i].name + ": no pose (PnP failed)");
    }
    Pose p;
    for (int k = 0; k < 3; ++k) {
      p.aa[k] = rvec.at<double>(k);
      p.t[k] = tvec.at<double>(k);
    }
    poses.push_back(p);
  }

  // Full optimisation: f, kappa1, Cx, Cy (+ sx when non-coplanar) and every pose. After
  // Willson's stages only if asked to refine; otherwise a run of no iterations, which
  // sets up the problem for the covariance at his end point.
  std::vector<int> fixed;
  if (coplanar) fixed.push_back(4);
  ceres::Problem problem;
  Solved s;
  if (!willson && options.full_optimization && options.nic_stage) {
    std::vector<int> nic = fixed;
    nic.push_back(2);
    nic.push_back(3);
    s = Optimise(views, options, intr, &poses, nic, /*basic=*/false);
    if (!s.ok) return Status::Degenerate("tsai: optimisation failed: " + s.message);
  }
  if (options.full_optimization) {
    TsaiOptions run = options;
    if (willson && !options.refine) run.max_iterations = 0;
    s = Optimise(views, run, intr, &poses, fixed, /*basic=*/false, &problem);
    if (!s.ok) return Status::Degenerate("tsai: full optimisation failed: " + s.message);
    if (!willson || options.refine) result.iterations += s.iterations;
  }
  result.camera.params = camera_params(intr);
  for (const Pose& p : poses) result.cam_from_board.push_back(p.ToRigid());
  result.camera.cam_from_world = result.cam_from_board.front();
  if (std::string e = result.camera.Validate(); !e.empty()) {
    return Status::Degenerate("tsai: the result is not a camera: " + e);
  }
  result.views = ComputeViewResiduals(result.camera, result.cam_from_board, views);
  result.rms_px = OverallRms(result.views);

  if (options.full_optimization && options.compute_covariance) {
    ceres::Covariance::Options copts;
    copts.algorithm_type = ceres::DENSE_SVD;
    // Willson's parameters span 1e-4 (kappa1) to 1e4 (Tz): J^T J is badly conditioned
    // although J (whose SVD DENSE_SVD takes) is not; accept it.
    copts.min_reciprocal_condition_number = 1e-30;
    ceres::Covariance cov(copts);
    const std::vector<std::pair<const double*, const double*>> blocks = {{intr, intr}};
    if (cov.Compute(blocks, &problem)) {
      double c[kIntr * kIntr];
      cov.GetCovarianceBlock(intr, intr, c);
      const int free_params =
          kIntr - static_cast<int>(fixed.size()) + 6 * static_cast<int>(views.size());
      const double sigma2 = 2.0 * s.final_cost / std::max(1, s.residuals - free_params);
      result.param_stddev.assign(9, 0.0);
      for (int k = 0; k < kIntr; ++k)
        result.param_stddev[k] = std::sqrt(std::max(0.0, c[k * kIntr + k] * sigma2));
      for (int k : fixed) result.param_stddev[k] = 0;
    }
  }
  return result;
}

}  // namespace ocelli
