// Rigid transforms, named target_from_source: p_in_cam = cam_from_world * p_in_world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ocelli {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t)
      : rotation(q.normalized()), translation(t) {}
  Rigid3d(const Eigen::Matrix3d& R, const Eigen::Vector3d& t)
      : rotation(Eigen::Quaterniond(R).normalized()), translation(t) {}

  static Rigid3d FromMatrix4(const Eigen::Matrix4d& m) {
    return Rigid3d(Eigen::Matrix3d(m.topLeftCorner<3, 3>()),
                   Eigen::Vector3d(m.topRightCorner<3, 1>()));
  }
  Eigen::Matrix4d ToMatrix4() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
    m.topRightCorner<3, 1>() = translation;
    return m;
  }
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const { return ToMatrix4().topRows<3>(); }
  Eigen::Matrix3d RotationMatrix() const { return rotation.toRotationMatrix(); }

  Rigid3d Inverse() const {
    Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3d(inv, -(inv * translation));
  }

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  // (a_from_b * b_from_c) = a_from_c
  Rigid3d operator*(const Rigid3d& b_from_c) const {
    return Rigid3d(rotation * b_from_c.rotation, rotation * b_from_c.translation + translation);
  }
};

// Rotation that turns a camera at `eye` to look at `target`, with image "up" roughly
// along -`up` in the image (x right, y down, z forward, as in OpenCV). Returns cam_from_world.
inline Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                      const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitX());
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_R;
  world_from_cam_R.col(0) = x;
  world_from_cam_R.col(1) = y;
  world_from_cam_R.col(2) = z;
  const Eigen::Matrix3d R = world_from_cam_R.transpose();
  return Rigid3d(R, -R * eye);
}

// A ray in world coordinates: origin + s * direction, direction of unit length.
struct Ray3d {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

}  // namespace ocelli
