#include "ocelli/camera/camera.h"

#include <ceres/jet.h>

#include <cmath>
#include <sstream>

#include "ocelli/util/check.h"
#include "ocelli/util/limits.h"

namespace ocelli {

Eigen::Vector2d Camera::ImgFromCam(const Eigen::Vector3d& p) const {
  OCELLI_CHECK_EQ(static_cast<int>(params.size()), CameraModelNumParams(model_id));
  Eigen::Vector2d uv;
  CameraModelImgFromCam(model_id, params.data(), p.x(), p.y(), p.z(), &uv.x(), &uv.y());
  return uv;
}

Eigen::Vector2d Camera::CamFromImg(const Eigen::Vector2d& uv) const {
  OCELLI_CHECK_EQ(static_cast<int>(params.size()), CameraModelNumParams(model_id));
  Eigen::Vector2d xy;
  CameraModelCamFromImg(model_id, params.data(), uv.x(), uv.y(), &xy.x(), &xy.y());
  return xy;
}

std::optional<Eigen::Vector2d> Camera::ImgFromWorld(const Eigen::Vector3d& p_in_world) const {
  const Eigen::Vector3d p = cam_from_world * p_in_world;
  if (p.z() <= 0) return std::nullopt;
  return ImgFromCam(p);
}

Ray3d Camera::WorldRayFromImg(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d xy = CamFromImg(uv);
  const Rigid3d world_from_cam = cam_from_world.Inverse();
  Ray3d ray;
  ray.origin = world_from_cam.translation;
  ray.direction = (world_from_cam.rotation * Eigen::Vector3d(xy.x(), xy.y(), 1.0)).normalized();
  return ray;
}

Eigen::Matrix<double, 2, 3> Camera::ImgFromWorldJacobian(const Eigen::Vector3d& p_in_world) const {
  using Jet = ceres::Jet<double, 3>;
  const Eigen::Vector3d p = cam_from_world * p_in_world;
  const Eigen::Matrix3d R = cam_from_world.RotationMatrix();
  std::vector<Jet> jp(params.begin(), params.end());
  Jet x(p.x()), y(p.y()), z(p.z());
  // d p_in_cam / d p_in_world = R.
  for (int k = 0; k < 3; ++k) {
    x.v[k] = R(0, k);
    y.v[k] = R(1, k);
    z.v[k] = R(2, k);
  }
  Jet u, v;
  CameraModelImgFromCam(model_id, jp.data(), x, y, z, &u, &v);
  Eigen::Matrix<double, 2, 3> J;
  J.row(0) = u.v.transpose();
  J.row(1) = v.v.transpose();
  return J;
}

Eigen::Matrix3d Camera::CalibrationMatrix() const {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  const double* p = params.data();
  switch (model_id) {
    case CameraModelId::kPinhole:
    case CameraModelId::kOpenCV:
      K << p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1;
      break;
    case CameraModelId::kZhang:
    case CameraModelId::kZhangInverse:
      K << p[0], p[2], p[3], 0, p[1], p[4], 0, 0, 1;
      break;
    case CameraModelId::kTsai: {
      const double dpx = p[TsaiModel::kDx] * p[TsaiModel::kNcx] / p[TsaiModel::kNfx];
      K << p[TsaiModel::kF] * p[TsaiModel::kSx] / dpx, 0, p[TsaiModel::kCx], 0,
          p[TsaiModel::kF] / p[TsaiModel::kDy], p[TsaiModel::kCy], 0, 0, 1;
      break;
    }
  }
  return K;
}

std::vector<double> Camera::OpenCVDistortion() const {
  const double* p = params.data();
  switch (model_id) {
    case CameraModelId::kPinhole:
      return {0, 0, 0, 0, 0};
    case CameraModelId::kOpenCV:
      return {p[4], p[5], p[6], p[7], p[8]};
    case CameraModelId::kZhang:
      if (p[2] == 0) return {p[5], p[6], 0, 0, 0};
      return {};
    default:
      return {};
  }
}

std::string Camera::Validate() const {
  std::ostringstream os;
  if (width <= 0 || height <= 0) {
    os << "image size " << width << "x" << height << " is not positive";
    return os.str();
  }
  if (width > kMaxImageSide || height > kMaxImageSide) {
    os << "image size " << width << "x" << height << " is larger than " << kMaxImageSide
       << " pixels a side";
    return os.str();
  }
  const int n = CameraModelNumParams(model_id);
  if (static_cast<int>(params.size()) != n) {
    os << "model " << CameraModelName(model_id) << " takes " << n << " parameters, got "
       << params.size();
    return os.str();
  }
  for (double v : params) {
    if (!std::isfinite(v)) return "a parameter is not finite";
  }
  const Eigen::Matrix4d T = cam_from_world.ToMatrix4();
  if (!T.allFinite()) return "cam_from_world is not finite";
  const Eigen::Matrix3d K = CalibrationMatrix();
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0)) return "focal length is not positive";
  return "";
}

}  // namespace ocelli
