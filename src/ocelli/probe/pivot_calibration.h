// Pivot calibration of a stylus tip: the tip is held still in a divot while the stylus
// is turned about it, so at every pose i
//
//   R_i * tip_in_body + t_i = pivot_in_world,
//
// three linear equations in the six unknowns (tip_in_body, pivot_in_world). Stacked over
// the poses they are solved by linear least squares ([R_i  -I] x = -t_i, Eigen's SVD),
// then optionally refined with Ceres under a Huber loss so that a few poses taken while
// the tip slipped do not pull the answer (the standard "algebraic two-step" of the
// image-guided-surgery literature, e.g. Yaniv 2015, "Which pivot calibration?").
//
// The tip is observable only when the stylus turned about two independent axes: turned
// about one axis alone, every tip on that axis fits equally well. The spread is measured
// on the eliminated system (R_i - R_mean) tip = -(t_i - t_mean): its smallest singular
// value over sqrt(n) is the RMS rotation (rad, small-angle) about the worst-constrained
// direction, and an error of the poses of s mm moves the tip by about s / spread.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/probe/stylus.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct PivotCalibrationOptions {
  // Fewer poses are refused.
  int min_poses = 10;
  // Less rotation about the worst-constrained direction is refused (ill-conditioned), deg.
  double min_rotation_spread_deg = 5;
  // Refine the linear solution with Ceres (Huber loss of this scale, mm); 0: linear only.
  double huber_mm = 0.5;
  std::string Validate() const;
};

struct PivotCalibration {
  Eigen::Vector3d tip_in_body_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d pivot_in_world_mm = Eigen::Vector3d::Zero();
  // Per pose |R_i tip + t_i - pivot|, mm, and their RMS and max.
  std::vector<double> residuals_mm;
  double residual_rms_mm = 0;
  double residual_max_mm = 0;
  // Standard deviation of the tip (per axis, the RMS over the axes) from the residuals'
  // spread through the normal equations, mm.
  double tip_sd_mm = 0;
  double rotation_spread_deg = 0;  // as above
  int poses = 0;
};

// InvalidArgument for bad options or fewer than min_poses poses; Degenerate when the
// rotation spread is below the minimum (the message says how much there was).
Result<PivotCalibration> CalibratePivot(const std::vector<StylusPose>& poses,
                                        const PivotCalibrationOptions& options = {});

}  // namespace ocelli
