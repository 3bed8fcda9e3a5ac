#include "ocelli/calib/zhang.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>
#include <sstream>

#include "ocelli/calib/reprojection_cost.h"
#include "ocelli/util/check.h"

namespace ocelli {

std::string ZhangOptions::Validate() const {
  if (model != CameraModelId::kZhang && model != CameraModelId::kZhangInverse) {
    return "model must be zhang or zhang_inverse";
  }
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (min_points_per_view < 4) return "min_points_per_view must be >= 4";
  return "";
}

namespace {

// Hartley's normalisation: centroid to the origin, mean distance sqrt(2).
Eigen::Matrix3d NormalisingTransform(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  double d = 0;
  for (const auto& p : pts) d += (p - c).norm();
  d /= static_cast<double>(pts.size());
  const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
  Eigen::Matrix3d T;
  T << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return T;
}

struct HomographyCost {
  HomographyCost(const Eigen::Vector2d& x, const Eigen::Vector2d& u) : x_(x), u_(u) {}
  template <typename T>
  bool operator()(const T* h, T* r) const {
    const T w = h[6] * x_.x() + h[7] * x_.y() + h[8];
    r[0] = (h[0] * x_.x() + h[1] * x_.y() + h[2]) / w - u_.x();
    r[1] = (h[3] * x_.x() + h[4] * x_.y() + h[5]) / w - u_.y();
    return true;
  }
  Eigen::Vector2d x_, u_;
};

// v_ij of Zhang's eq. (8), from columns i, j of H.
Eigen::Matrix<double, 6, 1> V(const Eigen::Matrix3d& H, int i, int j) {
  const Eigen::Vector3d hi = H.col(i), hj = H.col(j);
  Eigen::Matrix<double, 6, 1> v;
  v << hi(0) * hj(0), hi(0) * hj(1) + hi(1) * hj(0), hi(1) * hj(1), hi(2) * hj(0) + hi(0) * hj(2),
      hi(2) * hj(1) + hi(1) * hj(2), hi(2) * hj(2);
  return v;
}

// Zhang appendix C: R, t from A^-1 H, the board in front of the camera.
Rigid3d PoseFromHomography(const Eigen::Matrix3d& A, const Eigen::Matrix3d& H) {
  const Eigen::Matrix3d M = A.inverse() * H;
  double lambda = 1.0 / M.col(0).norm();
  if (M(2, 2) * lambda < 0) lambda = -lambda;  // t_z > 0
  const Eigen::Vector3d r1 = lambda * M.col(0), r2 = lambda * M.col(1);
  const Eigen::Vector3d t = lambda * M.col(2);
  Eigen::Matrix3d Q;
  Q << r1, r2, r1.cross(r2);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Q, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) R = -R;  // cannot happen for Q with det > 0; kept for safety
  return Rigid3d(R, t);
}

}  // namespace

Result<Eigen::Matrix3d> EstimateHomography(const std::vector<Eigen::Vector2d>& plane,
                                           const std::vector<Eigen::Vector2d>& pixels,
                                           bool refine) {
  OCELLI_CHECK_EQ(plane.size(), pixels.size());
  const int n = static_cast<int>(plane.size());
  if (n < 4) return Status::Degenerate("a homography needs >= 4 points, got " + std::to_string(n));
  const Eigen::Matrix3d Tx = NormalisingTransform(plane), Tu = NormalisingTransform(pixels);
  Eigen::MatrixXd L(2 * n, 9);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d x = Tx * plane[k].homogeneous();
    const Eigen::Vector3d u = Tu * pixels[k].homogeneous();
    L.row(2 * k) << x.x(), x.y(), 1, 0, 0, 0, -u.x() * x.x(), -u.x() * x.y(), -u.x();
    L.row(2 * k + 1) << 0, 0, 0, x.x(), x.y(), 1, -u.y() * x.x(), -u.y() * x.y(), -u.y();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(L, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  // A unique solution needs rank 8: the second smallest singular value clearly above 0.
  if (sv(7) < 1e-9 * sv(0)) {
    return Status::Degenerate("homography: points are collinear or repeated");
  }
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d H = Tu.inverse() * Hn * Tx;
  H /= H.norm();
  if (refine) {
    double hp[9];
    for (int k = 0; k < 9; ++k) hp[k] = H(k / 3, k % 3);
    ceres::Problem problem;
    for (int k = 0; k < n; ++k) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<HomographyCost, 2, 9>(
                                   new HomographyCost(plane[k], pixels[k])),
                               nullptr, hp);
    }
    problem.SetManifold(hp, new ceres::SphereManifold<9>());
    ceres::Solver::Options opts;
    opts.linear_solver_type = ceres::DENSE_QR;
    opts.max_num_iterations = 100;
    opts.function_tolerance = 1e-15;
    opts.gradient_tolerance = 1e-15;
    opts.parameter_tolerance = 1e-15;
    ceres::Solver::Summary summary;
    ceres::Solve(opts, &problem, &summary);
    if (summary.IsSolutionUsable()) {
      for (int k = 0; k < 9; ++k) H(k / 3, k % 3) = hp[k];
    }
  }
  return H;
}

Result<Eigen::Matrix<double, 5, 1>> ZhangClosedFormIntrinsics(
    const std::vector<Eigen::Matrix3d>& homographies, bool zero_skew) {
  const int m = static_cast<int>(homographies.size());
  if (m < (zero_skew ? 2 : 3)) {
    return Status::Degenerate(
        "closed-form intrinsics need >= " + std::to_string(zero_skew ? 2 : 3) + " views, got " +
        std::to_string(m));
  }
  // Condition: pixels scaled to about unit size. With N = [s 0 -s c; 0 s -s c'; 0 0 1],
  // N H = N A [r1 r2 t], so the closed form on N H yields N A (still upper triangular).
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double scale = 0;
  for (const Eigen::Matrix3d& H : homographies) {
    const Eigen::Vector3d o = H.col(2);
    c += o.hnormalized();
  }
  c /= m;
  for (const Eigen::Matrix3d& H : homographies) scale += (H.col(2).hnormalized() - c).norm();
  scale = scale / m + 1.0;
  Eigen::Matrix3d N;
  N << 1 / scale, 0, -c.x() / scale, 0, 1 / scale, -c.y() / scale, 0, 0, 1;

  Eigen::MatrixXd Vm(2 * m + (zero_skew ? 1 : 0), 6);
  for (int i = 0; i < m; ++i) {
    Eigen::Matrix3d H = N * homographies[i];
    H /= H.norm();
    Vm.row(2 * i) = V(H, 0, 1).transpose();
    Vm.row(2 * i + 1) = (V(H, 0, 0) - V(H, 1, 1)).transpose();
  }
  if (zero_skew) Vm.row(2 * m) << 0, 1, 0, 0, 0, 0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Vm, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (sv(4) < 1e-12 * sv(0)) {
    return Status::Degenerate(
        "closed-form intrinsics: the board poses do not constrain the camera (are the views "
        "parallel or related by a pure translation?)");
  }
  const Eigen::VectorXd b = svd.matrixV().col(5);
  const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
  const double den = B11 * B22 - B12 * B12;
  if (!(std::abs(den) > 0) || B11 == 0) {
    return Status::Degenerate("closed-form intrinsics: degenerate pose set (B is singular)");
  }
  const double v0 = (B12 * B13 - B11 * B23) / den;
  const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
  if (!(lambda / B11 > 0) || !(lambda * B11 / den > 0)) {
    return Status::Degenerate(
        "closed-form intrinsics: B is not positive definite (degenerate or inconsistent board "
        "poses)");
  }
  const double alpha = std::sqrt(lambda / B11);
  const double beta = std::sqrt(lambda * B11 / den);
  const double gamma = zero_skew ? 0.0 : -B12 * alpha * alpha * beta / lambda;
  const double u0 = gamma * v0 / beta - B13 * alpha * alpha / lambda;
  Eigen::Matrix3d An;
  An << alpha, gamma, u0, 0, beta, v0, 0, 0, 1;
  const Eigen::Matrix3d A = N.inverse() * An;
  Eigen::Matrix<double, 5, 1> out;
  out << A(0, 0), A(1, 1), A(0, 1), A(0, 2), A(1, 2);
  if (!out.allFinite()) return Status::Degenerate("closed-form intrinsics are not finite");
  return out;
}

Result<CalibrationResult> CalibrateZhang(const std::vector<ViewCorrespondences>& views,
                                         int image_width, int image_height,
                                         const ZhangOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return Status::InvalidArgument("zhang options: " + e);
  }
  if (image_width <= 0 || image_height <= 0) {
    return Status::InvalidArgument("image size must be positive");
  }
  const int min_views = options.fix_skew ? 2 : 3;
  if (static_cast<int>(views.size()) < min_views) {
    return Status::Degenerate("zhang: needs >= " + std::to_string(min_views) + " views, got " +
                              std::to_string(views.size()));
  }
  // 1. Homographies.
  std::vector<Eigen::Matrix3d> Hs;
  for (const ViewCorrespondences& v : views) {
    if (v.points.size() != v.pixels.size()) {
      return Status::InvalidArgument(v.name + ": points and pixels differ in number");
    }
    if (static_cast<int>(v.points.size()) < options.min_points_per_view) {
      return Status::InvalidArgument(
          v.name + ": " + std::to_string(v.points.size()) +
          " points, need >= " + std::to_string(options.min_points_per_view));
    }
    std::vector<Eigen::Vector2d> plane;
    for (const Eigen::Vector3d& p : v.points) {
      if (std::abs(p.z()) > 1e-9 * (1 + p.head<2>().norm())) {
        return Status::InvalidArgument(
            v.name +
            ": Zhang's method needs planar points (z = 0), got z = " + std::to_string(p.z()));
      }
      plane.push_back(p.head<2>());
    }
    Result<Eigen::Matrix3d> H = EstimateHomography(plane, v.pixels, options.refine_homographies);
    if (!H.ok()) return Status::Degenerate(v.name + ": " + H.status().message());
    Hs.push_back(*H);
  }
  // 2. Intrinsics, 3. extrinsics.
  Result<Eigen::Matrix<double, 5, 1>> a = ZhangClosedFormIntrinsics(Hs, options.fix_skew);
  if (!a.ok()) return a.status();
  const double alpha = (*a)(0), beta = (*a)(1), gamma = (*a)(2), u0 = (*a)(3), v0 = (*a)(4);
  Eigen::Matrix3d A;
  A << alpha, gamma, u0, 0, beta, v0, 0, 0, 1;
  std::vector<Rigid3d> poses;
  for (const Eigen::Matrix3d& H : Hs) poses.push_back(PoseFromHomography(A, H));

  // 4. Radial distortion by linear least squares (Zhang eq. 13, or its inverse form).
  double k1 = 0, k2 = 0;
  const bool inverse = options.model == CameraModelId::kZhangInverse;
  if (options.estimate_distortion) {
    int rows = 0;
    for (const auto& v : views) rows += 2 * static_cast<int>(v.points.size());
    Eigen::MatrixXd D(rows, 2);
    Eigen::VectorXd d(rows);
    int r = 0;
    const Eigen::Matrix3d Ainv = A.inverse();
    for (size_t i = 0; i < views.size(); ++i) {
      for (size_t k = 0; k < views[i].points.size(); ++k) {
        const Eigen::Vector3d pc = poses[i] * views[i].points[k];
        const Eigen::Vector2d xy = pc.hnormalized();
        const Eigen::Vector2d uv = (A * xy.homogeneous()).hnormalized();
        const Eigen::Vector2d obs = views[i].pixels[k];
        double r2;
        Eigen::Vector2d centred;
        if (!inverse) {
          r2 = xy.squaredNorm();  // ideal
          centred = uv - Eigen::Vector2d(u0, v0);
          d.segment<2>(r) = obs - uv;
        } else {
          r2 = (Ainv * obs.homogeneous()).hnormalized().squaredNorm();  // real
          centred = obs - Eigen::Vector2d(u0, v0);
          d.segment<2>(r) = uv - obs;
        }
        D.row(r) << centred.x() * r2, centred.x() * r2 * r2;
        D.row(r + 1) << centred.y() * r2, centred.y() * r2 * r2;
        r += 2;
      }
    }
    const Eigen::Vector2d k = D.colPivHouseholderQr().solve(d);
    k1 = k(0);
    k2 = k(1);
    if (!std::isfinite(k1) || !std::isfinite(k2)) k1 = k2 = 0;
  }

  CalibrationResult result;
  result.method = "zhang";
  result.camera.model_id = options.model;
  result.camera.width = image_width;
  result.camera.height = image_height;
  std::vector<double> intr = {alpha, beta, gamma, u0, v0, k1, k2};
  result.initial_params = intr;

  // 5. Levenberg-Marquardt over everything (Zhang eq. 14).
  std::vector<std::array<double, 6>> pose_params(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    const Eigen::Matrix3d R = poses[i].RotationMatrix();
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), pose_params[i].data());
    for (int k = 0; k < 3; ++k) pose_params[i][3 + k] = poses[i].translation(k);
  }
  ceres::Problem problem;
  int num_residuals = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    for (size_t k = 0; k < views[i].points.size(); ++k) {
      problem.AddResidualBlock(calib_internal::MakeReprojectionCost(
                                   options.model, views[i].points[k], views[i].pixels[k]),
                               nullptr, intr.data(), pose_params[i].data(),
                               pose_params[i].data() + 3);
      num_residuals += 2;
    }
  }
  std::vector<int> fixed;
  if (options.fix_skew) fixed.push_back(2);
  if (!options.estimate_distortion) {
    fixed.push_back(5);
    fixed.push_back(6);
  }
  if (!fixed.empty()) problem.SetManifold(intr.data(), new ceres::SubsetManifold(7, fixed));
  ceres::Solver::Options opts;
  opts.linear_solver_type = ceres::DENSE_SCHUR;
  opts.max_num_iterations = options.max_iterations;
  opts.function_tolerance = 1e-15;
  opts.gradient_tolerance = 1e-15;
  opts.parameter_tolerance = 1e-15;
  ceres::Solver::Summary summary;
  ceres::Solve(opts, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    return Status::Degenerate("zhang: refinement failed: " + summary.message);
  }
  result.iterations = static_cast<int>(summary.iterations.size());
  result.camera.params = intr;
  for (size_t i = 0; i < views.size(); ++i) {
    double Rm[9];
    ceres::AngleAxisToRotationMatrix(pose_params[i].data(), ceres::ColumnMajorAdapter3x3(Rm));
    const Eigen::Map<const Eigen::Matrix3d> R(Rm);
    result.cam_from_board.emplace_back(
        Eigen::Matrix3d(R),
        Eigen::Vector3d(pose_params[i][3], pose_params[i][4], pose_params[i][5]));
  }
  result.camera.cam_from_world = result.cam_from_board.front();
  if (std::string e = result.camera.Validate(); !e.empty()) {
    return Status::Degenerate("zhang: the result is not a camera: " + e);
  }
  result.views = ComputeViewResiduals(result.camera, result.cam_from_board, views);
  result.rms_px = OverallRms(result.views);

  if (options.compute_covariance) {
    ceres::Covariance::Options copts;
    copts.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(copts);
    std::vector<std::pair<const double*, const double*>> blocks = {{intr.data(), intr.data()}};
    if (cov.Compute(blocks, &problem)) {
      double c[49];
      cov.GetCovarianceBlock(intr.data(), intr.data(), c);
      const int free_params =
          7 - static_cast<int>(fixed.size()) + 6 * static_cast<int>(views.size());
      const double dof = std::max(1, num_residuals - free_params);
      const double sigma2 = 2.0 * summary.final_cost / dof;  // final_cost = SSE / 2
      result.param_stddev.resize(7);
      for (int k = 0; k < 7; ++k)
        result.param_stddev[k] = std::sqrt(std::max(0.0, c[k * 7 + k] * sigma2));
      for (int k : fixed) result.param_stddev[k] = 0;
    }
  }
  return result;
}

}  // namespace ocelli
