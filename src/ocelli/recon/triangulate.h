// Triangulation of one marker from calibrated cameras, in pixels of the images as
// captured (distorted): normalised DLT (geometry/triangulation.h, Sangveraphunsiri et al. 2009,
// section 4.3) on the undistorted normalised coordinates from Camera::CamFromImg, then
// Levenberg-Marquardt on the reprojection error in distorted pixels, then the
// covariance (J^T J / sigma^2)^-1 from the projection Jacobians at the solution.
//
// This binds geometry's camera-free solvers to Camera; it lives in recon because
// geometry sits below camera in the layer order.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/camera/rig.h"
#include "ocelli/geometry/triangulation.h"
#include "ocelli/util/status.h"

namespace ocelli {

// A camera with its pose cached as matrices, for repeated projection without
// quaternion conversion or heap allocation. Holds a pointer: the Camera must outlive it.
class CameraProjector {
 public:
  static constexpr int kMaxParams = 16;

  explicit CameraProjector(const Camera& camera);

  const Camera& camera() const { return *camera_; }
  const Matrix34d& cam_from_world() const { return cam_from_world_; }
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Matrix3d& world_from_cam_rotation() const { return world_from_cam_rotation_; }
  const Eigen::Vector3d& center_in_world() const { return center_; }

  // Distorted pixel of a world point and d(u,v)/d(p_in_world) (2x3, px/mm): the same
  // numbers as Camera::ImgFromWorld / ImgFromWorldJacobian, which allocate a Jet vector
  // per call. Written out by hand and inline for the models most rigs use (pinhole,
  // OpenCV): LM and the covariance call this per view and per pass, and inlined the
  // views' divisions overlap. The other models go through Jets on the stack. false if
  // the point is not in front of the camera (z <= 0).
  bool ProjectWithJacobian(const Eigen::Vector3d& p_in_world, Eigen::Vector2d* uv,
                           Matrix23d* J) const {
    const Eigen::Vector3d p = rotation_ * p_in_world + translation_;
    if (!(p.z() > 0)) return false;
    const CameraModelId model = camera_->model_id;
    if (model == CameraModelId::kPinhole || model == CameraModelId::kOpenCV)
      return ProjectWithJacobianByHand(p, uv, J);
    return ProjectWithJacobianByJets(p, uv, J);
  }
  // The projection alone (no Jets): for checks of a point already solved.
  bool Project(const Eigen::Vector3d& p_in_world, Eigen::Vector2d* uv) const;
  // Normalised undistorted coordinates of a pixel, as Camera::CamFromImg; inline for
  // the pinhole model (the correspondence calls it for every detection).
  Eigen::Vector2d CamFromImg(const Eigen::Vector2d& uv) const {
    if (camera_->model_id == CameraModelId::kPinhole) {
      const double* q = camera_->params.data();
      return Eigen::Vector2d((uv.x() - q[2]) / q[0], (uv.y() - q[3]) / q[1]);
    }
    return camera_->CamFromImg(uv);
  }
  // Pixel -> world ray (unit direction from the centre); as Camera::WorldRayFromImg.
  Ray3d WorldRay(const Eigen::Vector2d& uv) const { return WorldRayOfNormalized(CamFromImg(uv)); }
  // The world ray through normalised undistorted coordinates (CamFromImg's). The
  // direction is normalised before the rotation, which keeps the length: one division.
  Ray3d WorldRayOfNormalized(const Eigen::Vector2d& xy) const {
    const double inv = 1.0 / std::sqrt(xy.squaredNorm() + 1.0);
    Ray3d ray;
    ray.origin = center_;
    ray.direction = world_from_cam_rotation_ * Eigen::Vector3d(xy.x() * inv, xy.y() * inv, inv);
    return ray;
  }

 private:
  // p_in_cam with z > 0.
  bool ProjectWithJacobianByHand(const Eigen::Vector3d& p, Eigen::Vector2d* uv, Matrix23d* J) const;
  bool ProjectWithJacobianByJets(const Eigen::Vector3d& p, Eigen::Vector2d* uv, Matrix23d* J) const;

  const Camera* camera_;
  Matrix34d cam_from_world_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  Eigen::Matrix3d world_from_cam_rotation_;
  Eigen::Vector3d center_;
};

// One projector per camera of a rig, in rig order.
std::vector<CameraProjector> MakeProjectors(const Rig& rig);

struct TriangulationOptions {
  // Refine the linear estimate by LM on the distorted reprojection error. Without it the
  // result is the DLT point (the papers' "LS"; with it their "LM").
  bool refine_lm = true;
  // Where LM starts: the normalised DLT (the papers' LS + LM), or the point nearest to
  // the rays in the least-squares sense (a 3x3 solve instead of a 4x4 eigen-decomposition,
  // a third of the triangulation's time at 100 markers x 16 cameras). LM converges to the
  // same minimum of the reprojection error from either; without refine_lm it is the DLT.
  enum class LmStart { kDlt, kRays };
  LmStart lm_start = LmStart::kRays;
  PointLmOptions lm;
  // 2-D noise of the observations, px per coordinate: scales the covariance.
  // Default 0.3 px: a sub-pixel sphere centre.
  double sigma_px = 0.3;
  std::string Validate() const;
  bool operator==(const TriangulationOptions&) const = default;
};

struct TriangulatedPoint {
  Eigen::Vector3d p_in_world = Eigen::Vector3d::Zero();  // mm (LM, or DLT without LM)
  Eigen::Vector3d p_linear = Eigen::Vector3d::Zero();    // the linear estimate LM started at
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // mm^2 at p_in_world
  double rms_px = 0;  // RMS reprojection error over the views, sqrt(sum |r|^2 / n)
  int n_views = 0;
  int lm_iterations = 0;
  // The view with the largest reprojection error at p_in_world, and that error squared
  // (px^2): for rejecting outliers without projecting every view again.
  int worst_view = -1;
  double worst_sq_error_px2 = 0;
};

// The largest number of views one triangulation takes (stack buffers).
inline constexpr int kMaxTriangulationViews = 64;

// views[i] sees the marker at uv_px[i] (distorted pixels). Degenerate (Status) when
// fewer than 2 views, parallel rays, or the point is behind a camera. No heap
// allocation on success.
Result<TriangulatedPoint> TriangulatePoint(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           const TriangulationOptions& options);

// The same with the normalised undistorted coordinates of the observations already
// known (Camera::CamFromImg of uv_px), which saves the iterated undistortion of some
// models. With refine_lm, a non-null `lm_start` is where LM starts instead of
// options.lm_start's point: a point the caller already has near the minimum (the
// correspondence's least-squares point of the same rays, say), which saves computing it
// again. LM reaches the same minimum; p_linear is then that point.
Result<TriangulatedPoint> TriangulatePoint(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           std::span<const Eigen::Vector2d> xy_normalized,
                                           const TriangulationOptions& options,
                                           const Eigen::Vector3d* lm_start = nullptr);

// The point nearest to the views' rays through xy_normalized (Camera::CamFromImg), in
// the least-squares sense; Degenerate when the rays are (nearly) parallel.
Result<Eigen::Vector3d> NearestPointToRays(std::span<const CameraProjector* const> views,
                                           std::span<const Eigen::Vector2d> xy_normalized);

// Convenience for callers with a rig and camera indices into rig.cameras (allocates the
// projectors; use the span form in loops).
Result<TriangulatedPoint> TriangulatePoint(const Rig& rig, std::span<const int> camera_indices,
                                           std::span<const Eigen::Vector2d> uv_px,
                                           const TriangulationOptions& options);

// The Cramer-Rao bound of a point seen by `views` with isotropic Gaussian 2-D noise
// sigma_px: (sum_i J_i^T J_i / sigma^2)^-1 with J_i the projection Jacobians at the true
// point. nullopt if the point is behind a camera or the information is singular.
std::optional<Eigen::Matrix3d> PointCramerRaoBound(std::span<const CameraProjector* const> views,
                                                   const Eigen::Vector3d& p_in_world,
                                                   double sigma_px);

inline bool CameraProjector::ProjectWithJacobianByHand(const Eigen::Vector3d& p,
                                                       Eigen::Vector2d* uv, Matrix23d* J) const {
  const double* q = camera_->params.data();
  const double iz = 1.0 / p.z();
  const double a = p.x() * iz, b = p.y() * iz;
  // d(a, b) / d p_in_world: the perspective division after the rotation.
  Matrix23d dab;
  dab.row(0) = (rotation_.row(0) - a * rotation_.row(2)) * iz;
  dab.row(1) = (rotation_.row(1) - b * rotation_.row(2)) * iz;
  if (camera_->model_id == CameraModelId::kPinhole) {  // u = fx a + cx, v = fy b + cy
    uv->x() = q[0] * a + q[2];
    uv->y() = q[1] * b + q[3];
    J->row(0) = q[0] * dab.row(0);
    J->row(1) = q[1] * dab.row(1);
    return true;
  }
  const double k1 = q[4], k2 = q[5], p1 = q[6], p2 = q[7], k3 = q[8];
  const double r2 = a * a + b * b;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
  const double xd = a * radial + 2 * p1 * a * b + p2 * (r2 + 2 * a * a);
  const double yd = b * radial + p1 * (r2 + 2 * b * b) + 2 * p2 * a * b;
  // d(xd, yd) / d(a, b).
  const double cross = 2 * a * b * dradial + 2 * p1 * a + 2 * p2 * b;
  const double d00 = radial + 2 * a * a * dradial + 2 * p1 * b + 6 * p2 * a;
  const double d11 = radial + 2 * b * b * dradial + 6 * p1 * b + 2 * p2 * a;
  // Both models: u = fx xd + cx, v = fy yd + cy (params fx fy cx cy first).
  uv->x() = q[0] * xd + q[2];
  uv->y() = q[1] * yd + q[3];
  J->row(0) = q[0] * (d00 * dab.row(0) + cross * dab.row(1));
  J->row(1) = q[1] * (cross * dab.row(0) + d11 * dab.row(1));
  return true;
}

}  // namespace ocelli
