#include "ocelli/recon/triangulate.h"

#include <ceres/jet.h>

#include <array>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {

CameraProjector::CameraProjector(const Camera& camera) : camera_(&camera) {
  OCELLI_CHECK_EQ(static_cast<int>(camera.params.size()), CameraModelNumParams(camera.model_id));
  OCELLI_CHECK_LE(static_cast<int>(camera.params.size()), kMaxParams);
  rotation_ = camera.cam_from_world.RotationMatrix();
  translation_ = camera.cam_from_world.translation;
  cam_from_world_.leftCols<3>() = rotation_;
  cam_from_world_.col(3) = translation_;
  world_from_cam_rotation_ = rotation_.transpose();
  center_ = -world_from_cam_rotation_ * translation_;
}

bool CameraProjector::ProjectWithJacobianByJets(const Eigen::Vector3d& p, Eigen::Vector2d* uv,
                                                Matrix23d* J) const {
  using Jet = ceres::Jet<double, 3>;
  const int n = static_cast<int>(camera_->params.size());
  std::array<Jet, kMaxParams> params;
  for (int i = 0; i < n; ++i) params[i] = Jet(camera_->params[i]);
  Jet x(p.x()), y(p.y()), z(p.z());
  // d p_in_cam / d p_in_world = R.
  for (int k = 0; k < 3; ++k) {
    x.v[k] = rotation_(0, k);
    y.v[k] = rotation_(1, k);
    z.v[k] = rotation_(2, k);
  }
  Jet u, v;
  CameraModelImgFromCam(camera_->model_id, params.data(), x, y, z, &u, &v);
  uv->x() = u.a;
  uv->y() = v.a;
  J->row(0) = u.v.transpose();
  J->row(1) = v.v.transpose();
  return true;
}

bool CameraProjector::Project(const Eigen::Vector3d& p_in_world, Eigen::Vector2d* uv) const {
  const Eigen::Vector3d p = rotation_ * p_in_world + translation_;
  if (!(p.z() > 0)) return false;
  double u = 0, v = 0;
  CameraModelImgFromCam(camera_->model_id, camera_->params.data(), p.x(), p.y(), p.z(), &u, &v);
  uv->x() = u;
  uv->y() = v;
  return true;
}

std::vector<CameraProjector> MakeProjectors(const Rig& rig) {
  std::vector<CameraProjector> out;
  out.reserve(rig.cameras.size());
  for (const Camera& c : rig.cameras) out.emplace_back(c);
  return out;
}

std::string TriangulationOptions::Validate() const {
  if (!(sigma_px > 0)) return "sigma_px must be > 0";
  const std::string e = lm.Validate();
  if (!e.empty()) return "lm: " + e;
  return "";
}

Result<Eigen::Vector3d> NearestPointToRays(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> xy_normalized) {
  RayLeastSquares nearest;
  for (size_t i = 0; i < views.size(); ++i)
    nearest.Add(views[i]->WorldRayOfNormalized(xy_normalized[i]));
  // Two rays at angle t give det / (trace / 3)^3 of about sin(t)^2 (det = 2 sin(t)^2,
  // trace 4): below 1e-12 the rays are parallel to 1e-6 rad, as TriangulateDlt's check.
  const double scale = nearest.normal.trace() / 3.0;
  if (!(nearest.normal.determinant() > 1e-12 * scale * scale * scale)) {
    return Status::Degenerate("triangulation: the rays are parallel");
  }
  const Eigen::Vector3d X = nearest.Solve();
  if (!X.allFinite()) return Status::Degenerate("triangulation: the rays are parallel");
  return X;
}

Result<TriangulatedPoint> TriangulatePoint(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           const TriangulationOptions& options) {
  const int n = static_cast<int>(views.size());
  OCELLI_CHECK_EQ(n, static_cast<int>(uv_px.size()));
  OCELLI_CHECK_LE(n, kMaxTriangulationViews);
  std::array<Eigen::Vector2d, kMaxTriangulationViews> xy;
  for (int i = 0; i < n; ++i) xy[i] = views[i]->CamFromImg(uv_px[i]);
  return TriangulatePoint(views, uv_px, std::span(xy.data(), n), options);
}

Result<TriangulatedPoint> TriangulatePoint(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           std::span<const Eigen::Vector2d> xy_normalized,
                                           const TriangulationOptions& options,
                                           const Eigen::Vector3d* lm_start) {
  const int n = static_cast<int>(views.size());
  OCELLI_CHECK_EQ(n, static_cast<int>(uv_px.size()));
  OCELLI_CHECK_EQ(n, static_cast<int>(xy_normalized.size()));
  OCELLI_CHECK_LE(n, kMaxTriangulationViews);
  if (n < 2) return Status::Degenerate("triangulation needs at least 2 views");
  Eigen::Vector3d X;
  if (options.refine_lm && lm_start && lm_start->allFinite()) {
    X = *lm_start;
  } else if (options.refine_lm && options.lm_start == TriangulationOptions::LmStart::kRays) {
    Result<Eigen::Vector3d> start = NearestPointToRays(views, xy_normalized);
    if (!start.ok()) return start.status();
    X = *start;
  } else {
    std::array<Matrix34d, kMaxTriangulationViews> poses;
    for (int i = 0; i < n; ++i) poses[i] = views[i]->cam_from_world();
    Result<Eigen::Vector3d> dlt = TriangulateDlt(std::span(poses.data(), n), xy_normalized);
    if (!dlt.ok()) return dlt.status();
    X = *dlt;
  }

  TriangulatedPoint out;
  out.p_linear = X;
  out.n_views = n;
  auto residual = [&](int i, const Eigen::Vector3d& x, Eigen::Vector2d* r, Matrix23d* J) {
    Eigen::Vector2d uv;
    if (!views[i]->ProjectWithJacobian(x, &uv, J)) return false;
    *r = uv - uv_px[i];
    return true;
  };
  PointLmSummary summary;
  if (options.refine_lm) {
    if (!RefinePointLm(n, residual, options.lm, &X, &summary)) {
      return Status::Degenerate("triangulation: the start point is behind a camera");
    }
    out.lm_iterations = summary.iterations;
  } else {
    // Information and cost at the DLT point, for the covariance and the residual.
    Eigen::Vector2d r;
    Matrix23d J;
    for (int i = 0; i < n; ++i) {
      if (!residual(i, X, &r, &J))
        return Status::Degenerate("triangulation: point behind a camera");
      summary.information.noalias() += J.transpose() * J;
      const double e2 = r.squaredNorm();
      summary.final_cost += 0.5 * e2;
      if (summary.worst_view < 0 || e2 > summary.worst_sq_residual) {
        summary.worst_view = i;
        summary.worst_sq_residual = e2;
      }
    }
  }
  out.worst_view = summary.worst_view;
  out.worst_sq_error_px2 = summary.worst_sq_residual;
  out.p_in_world = X;
  out.rms_px = std::sqrt(2.0 * summary.final_cost / n);
  const auto cov = PointCovarianceFromInformation(summary.information, options.sigma_px);
  if (!cov) return Status::Degenerate("triangulation: singular information (parallel rays)");
  out.covariance = *cov;
  return out;
}

Result<TriangulatedPoint> TriangulatePoint(const Rig& rig, std::span<const int> camera_indices,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           const TriangulationOptions& options) {
  std::vector<CameraProjector> projectors;
  std::vector<const CameraProjector*> views;
  projectors.reserve(camera_indices.size());
  for (int i : camera_indices) {
    if (i < 0 || i >= static_cast<int>(rig.cameras.size())) {
      return Status::InvalidArgument("camera index " + std::to_string(i) + " not in the rig");
    }
    projectors.emplace_back(rig.cameras[i]);
  }
  for (const CameraProjector& p : projectors) views.push_back(&p);
  return TriangulatePoint(views, uv_px, options);
}

std::optional<Eigen::Matrix3d> PointCramerRaoBound(std::span<const CameraProjector* const> views,
                                                   const Eigen::Vector3d& p_in_world,
                                                   double sigma_px) {
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  Eigen::Vector2d uv;
  Matrix23d J;
  for (const CameraProjector* v : views) {
    if (!v->ProjectWithJacobian(p_in_world, &uv, &J)) return std::nullopt;
    info.noalias() += J.transpose() * J;
  }
  return PointCovarianceFromInformation(info, sigma_px);
}

}  // namespace ocelli
