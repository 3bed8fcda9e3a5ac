#include "ocelli/probe/pivot_calibration.h"

#include <ceres/ceres.h>

#include <Eigen/SVD>
#include <cmath>
#include <sstream>

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct PivotResidual {
  PivotResidual(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : R(R), t(t) {}
  template <typename T>
  bool operator()(const T* tip, const T* pivot, T* r) const {
    for (int k = 0; k < 3; ++k) {
      r[k] = R(k, 0) * tip[0] + R(k, 1) * tip[1] + R(k, 2) * tip[2] + T(t[k]) - pivot[k];
    }
    return true;
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

}  // namespace

std::string PivotCalibrationOptions::Validate() const {
  if (min_poses < 3) return "min_poses must be >= 3";
  if (!(min_rotation_spread_deg >= 0 && min_rotation_spread_deg < 90))
    return "min_rotation_spread_deg must be in [0, 90)";
  if (!(huber_mm >= 0 && std::isfinite(huber_mm))) return "huber_mm must be >= 0";
  return "";
}

Result<PivotCalibration> CalibratePivot(const std::vector<StylusPose>& poses,
                                        const PivotCalibrationOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return Status::InvalidArgument(e);
  const int n = static_cast<int>(poses.size());
  if (n < options.min_poses) {
    return Status::InvalidArgument("pivot calibration needs at least " +
                                   std::to_string(options.min_poses) + " poses, got " +
                                   std::to_string(n));
  }
  std::vector<Eigen::Matrix3d> R(n);
  Eigen::Matrix3d R_mean = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    R[i] = poses[i].world_from_body.RotationMatrix();
    R_mean += R[i] / n;
  }
  // The spread: the eliminated system's smallest singular value.
  Eigen::MatrixXd C(3 * n, 3);
  for (int i = 0; i < n; ++i) C.middleRows<3>(3 * i) = R[i] - R_mean;
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::MatrixXd>(C).singularValues();
  PivotCalibration out;
  out.poses = n;
  out.rotation_spread_deg = std::asin(std::min(1.0, sv[2] / std::sqrt(n))) / kDeg;
  if (out.rotation_spread_deg < options.min_rotation_spread_deg) {
    std::ostringstream os;
    os.precision(3);
    os << "the stylus turned too little about the tip: " << out.rotation_spread_deg
       << " deg RMS about the worst-constrained direction, need " << options.min_rotation_spread_deg
       << " (tilt it to and fro in two directions around the held tip)";
    return Status::Degenerate(os.str());
  }

  Eigen::MatrixXd A(3 * n, 6);
  Eigen::VectorXd b(3 * n);
  for (int i = 0; i < n; ++i) {
    A.block<3, 3>(3 * i, 0) = R[i];
    A.block<3, 3>(3 * i, 3) = -Eigen::Matrix3d::Identity();
    b.segment<3>(3 * i) = -poses[i].world_from_body.translation;
  }
  const Eigen::VectorXd x = A.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(b);
  double tip[3] = {x[0], x[1], x[2]}, pivot[3] = {x[3], x[4], x[5]};

  if (options.huber_mm > 0) {
    ceres::Problem problem;
    for (int i = 0; i < n; ++i) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PivotResidual, 3, 3, 3>(
                                   new PivotResidual(R[i], poses[i].world_from_body.translation)),
                               new ceres::HuberLoss(options.huber_mm), tip, pivot);
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 50;
    so.function_tolerance = 1e-14;
    so.parameter_tolerance = 1e-14;
    so.gradient_tolerance = 1e-16;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
  }
  out.tip_in_body_mm = Eigen::Vector3d(tip[0], tip[1], tip[2]);
  out.pivot_in_world_mm = Eigen::Vector3d(pivot[0], pivot[1], pivot[2]);
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    const double r =
        (R[i] * out.tip_in_body_mm + poses[i].world_from_body.translation - out.pivot_in_world_mm)
            .norm();
    out.residuals_mm.push_back(r);
    ss += r * r;
    out.residual_max_mm = std::max(out.residual_max_mm, r);
  }
  out.residual_rms_mm = std::sqrt(ss / n);
  // Covariance sigma^2 (A^T A)^-1 with sigma^2 the residual variance per coordinate.
  const double dof = std::max(1, 3 * n - 6);
  const Eigen::Matrix<double, 6, 6> cov = (ss / dof) * (A.transpose() * A).inverse();
  out.tip_sd_mm = std::sqrt(cov.topLeftCorner<3, 3>().trace() / 3);
  return out;
}

}  // namespace ocelli
