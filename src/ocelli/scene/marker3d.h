// A reconstructed and tracked 3-D marker in one frame set.
#pragma once

#include <Eigen/Core>

#include "ocelli/util/ids.h"

namespace ocelli {

struct Marker3d {
  MarkerId id;
  Eigen::Vector3d p_in_world = Eigen::Vector3d::Zero();  // mm
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // mm^2, from the projection Jacobians
  int n_cameras = 0;                                     // cameras used in the triangulation
  double residual_px = 0;                                // RMS reprojection error
  bool predicted = false;  // coasting: not seen this frame, position is the prediction
  // The 3-D track's causal Kalman estimate after this frame set (for live use): position
  // (mm), velocity (mm/s) and their standard deviations per axis. Zero when not tracked.
  Eigen::Vector3d filtered_p_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mm_per_s = Eigen::Vector3d::Zero();
  double filtered_sd_mm = 0;
  double velocity_sd_mm_per_s = 0;
};

}  // namespace ocelli
