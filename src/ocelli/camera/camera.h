// A calibrated camera: intrinsic model + pose in the world (cam_from_world, mm).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "ocelli/camera/camera_models.h"
#include "ocelli/geometry/rigid3.h"
#include "ocelli/util/ids.h"

namespace ocelli {

struct Camera {
  CameraId camera_id;
  CameraModelId model_id = CameraModelId::kPinhole;
  int width = 0;
  int height = 0;
  std::vector<double> params;  // layout: see camera_models.h
  Rigid3d cam_from_world;      // world units are millimetres

  // p_in_cam -> distorted pixel. No visibility check (z <= 0 gives garbage).
  Eigen::Vector2d ImgFromCam(const Eigen::Vector3d& p_in_cam) const;
  // pixel -> normalised undistorted ray (x/z, y/z).
  Eigen::Vector2d CamFromImg(const Eigen::Vector2d& uv) const;
  // World point -> pixel; nullopt if behind the camera (z <= 0).
  std::optional<Eigen::Vector2d> ImgFromWorld(const Eigen::Vector3d& p_in_world) const;
  // Pixel -> ray in world coordinates from the projection centre (unit direction).
  Ray3d WorldRayFromImg(const Eigen::Vector2d& uv) const;
  // d(u,v)/d(p_in_world), 2x3, by autodiff through the model.
  Eigen::Matrix<double, 2, 3> ImgFromWorldJacobian(const Eigen::Vector3d& p_in_world) const;

  // The linear part: K with skew where the model has it (fx, fy, cx, cy otherwise;
  // for Tsai in pixels: f*sx/dpx, f/dpy).
  Eigen::Matrix3d CalibrationMatrix() const;
  // OpenCV distortion coefficients (k1, k2, p1, p2, k3) where the model has an exact
  // OpenCV equivalent (pinhole, zhang with gamma = 0, opencv); empty otherwise.
  std::vector<double> OpenCVDistortion() const;
  Eigen::Vector3d CenterInWorld() const { return cam_from_world.Inverse().translation; }
  bool InImage(const Eigen::Vector2d& uv) const {
    return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
  }
  // "" if the parameters fit the model, else what is wrong.
  std::string Validate() const;
};

}  // namespace ocelli
