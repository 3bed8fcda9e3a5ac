// Offline estimates of one track over a whole recording: the causal Kalman filter of
// track/motion_model.h run forward, then the Rauch-Tung-Striebel backward pass (Rauch,
// Tung & Striebel, "Maximum likelihood estimates of linear dynamic systems", 1965;
// Bar-Shalom et al. 2001, sec. 8.6), which gives every sample the estimate from all
// samples, before and after it. Same model as the live filter (white-jerk constant
// acceleration, innovation-driven inflation); the forward pass starts from the prior
// instead of two-point differencing, which the backward pass makes unnecessary.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "ocelli/track/motion_model.h"

namespace ocelli {

struct TrackEstimate {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // unit (mm)
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // unit/s
  double position_sd = 0;                              // per axis
  double velocity_sd = 0;                              // per axis
};

struct TrackEstimates {
  std::vector<TrackEstimate> filtered;  // from the samples up to each one (causal)
  std::vector<TrackEstimate> smoothed;  // from all samples
};

// times_s non-decreasing; variances: each sample's measurement variance per axis (> 0).
// The three spans have one entry per sample. Throws CheckError on invalid input.
TrackEstimates FilterAndSmooth(std::span<const double> times_s,
                               std::span<const Eigen::Vector3d> positions,
                               std::span<const double> variances,
                               const ConstantAccelerationOptions& options);

}  // namespace ocelli
