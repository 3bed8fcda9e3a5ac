// Ceres cost functions shared by the calibrations: the reprojection error of a known
// point through a camera model (camera_models.h), autodiff through ImgFromCam.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "ocelli/camera/camera_models.h"
#include "ocelli/util/check.h"

namespace ocelli::calib_internal {

// residual = ImgFromCam(R(aa) X + t) - observed, pixels. Blocks: intrinsics
// (Model::kNumParams), angle-axis (3), translation (3).
template <typename Model>
struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector3d& point, const Eigen::Vector2d& observed)
      : point_(point), observed_(observed) {}
  template <typename T>
  bool operator()(const T* intrinsics, const T* angle_axis, const T* translation,
                  T* residual) const {
    const T p[3] = {T(point_.x()), T(point_.y()), T(point_.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(angle_axis, p, q);
    for (int k = 0; k < 3; ++k) q[k] += translation[k];
    T u, v;
    Model::ImgFromCam(intrinsics, q[0], q[1], q[2], &u, &v);
    residual[0] = u - T(observed_.x());
    residual[1] = v - T(observed_.y());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& point, const Eigen::Vector2d& obs) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, Model::kNumParams, 3, 3>(
        new ReprojectionCost(point, obs));
  }
  Eigen::Vector3d point_;
  Eigen::Vector2d observed_;
};

// Two chained poses: p_cam = cam_from_world (aa_c, t_c) * world_from_board (aa_b, t_b) * X.
// Blocks: intrinsics, aa_c, t_c, aa_b, t_b. Used by the rig bundle adjustment.
template <typename Model>
struct ChainedReprojectionCost {
  ChainedReprojectionCost(const Eigen::Vector3d& point, const Eigen::Vector2d& observed)
      : point_(point), observed_(observed) {}
  template <typename T>
  bool operator()(const T* intrinsics, const T* aa_c, const T* t_c, const T* aa_b, const T* t_b,
                  T* residual) const {
    const T p[3] = {T(point_.x()), T(point_.y()), T(point_.z())};
    T w[3], q[3];
    ceres::AngleAxisRotatePoint(aa_b, p, w);
    for (int k = 0; k < 3; ++k) w[k] += t_b[k];
    ceres::AngleAxisRotatePoint(aa_c, w, q);
    for (int k = 0; k < 3; ++k) q[k] += t_c[k];
    T u, v;
    Model::ImgFromCam(intrinsics, q[0], q[1], q[2], &u, &v);
    residual[0] = u - T(observed_.x());
    residual[1] = v - T(observed_.y());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector3d& point, const Eigen::Vector2d& obs) {
    return new ceres::AutoDiffCostFunction<ChainedReprojectionCost, 2, Model::kNumParams, 3, 3, 3,
                                           3>(new ChainedReprojectionCost(point, obs));
  }
  Eigen::Vector3d point_;
  Eigen::Vector2d observed_;
};

// Runtime dispatch to the templated costs for the models calibration supports.
inline ceres::CostFunction* MakeReprojectionCost(CameraModelId id, const Eigen::Vector3d& point,
                                                 const Eigen::Vector2d& obs) {
  switch (id) {
#define OCELLI_CASE(M) \
  case M::kId:         \
    return ReprojectionCost<M>::Create(point, obs);
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown model");
}

inline ceres::CostFunction* MakeChainedReprojectionCost(CameraModelId id,
                                                        const Eigen::Vector3d& point,
                                                        const Eigen::Vector2d& obs) {
  switch (id) {
#define OCELLI_CASE(M) \
  case M::kId:         \
    return ChainedReprojectionCost<M>::Create(point, obs);
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown model");
}

}  // namespace ocelli::calib_internal
