// A tracked rigid body in one frame set: its pose (world_from_body: a point x in the
// body frame is at rotation * x + translation in the world, mm), how well its markers
// fit, and which 3-D markers it took.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "ocelli/util/ids.h"

namespace ocelli {

struct BodyPose {
  std::string name;  // the body's name in its definition
  Eigen::Quaterniond world_from_body_rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d world_from_body_translation = Eigen::Vector3d::Zero();  // mm
  // Covariance of the pose, 6x6: a small rotation about the world axes (rad) first, then
  // the translation (mm). Zero when not estimated.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rmse_mm = 0;      // RMS distance of the matched markers from the body's design
  int n_markers = 0;       // markers of the design found this frame set
  bool predicted = false;  // not found this frame set: the pose is the prediction
  // The 3-D markers the body took, in the design's marker order (invalid where missing).
  std::vector<MarkerId> marker_ids;
};

}  // namespace ocelli
