// The stylus: a rigid body (docs/bodies.md) with a ball tip, seen as a stream of poses.
//
// Conventions: a pose is world_from_body (p_in_world = R * p_in_body + t, mm); the tip
// is the centre of the tip ball, `tip_in_body_mm` in the body frame, so at a pose the
// tip is at R * tip_in_body_mm + t. The stylus calibration file (YAML) holds what pivot
// calibration measured:
//
//   # ocelli stylus tip (docs/probe.md)
//   body: stylus
//   tip_in_body_mm: [0, 0, -130]
//   tip_radius_mm: 3          # the ball's radius (from its maker; not measured)
//   pivot_in_world_mm: [..]   # where the tip was held during the calibration
//   residual_rms_mm: 0.05
//   residual_max_mm: 0.12
//   poses: 300
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/geometry/rigid3.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct StylusPose {
  int64_t frame = 0;
  double time_s = 0;
  Rigid3d world_from_body;
};

struct StylusTip {
  std::string body;  // the body's name in bodies.csv
  Eigen::Vector3d tip_in_body_mm = Eigen::Vector3d::Zero();
  double tip_radius_mm = 0;
  // What the calibration measured (informative; not needed to touch).
  Eigen::Vector3d pivot_in_world_mm = Eigen::Vector3d::Zero();
  double residual_rms_mm = 0;
  double residual_max_mm = 0;
  int poses = 0;

  Eigen::Vector3d TipInWorld(const Rigid3d& world_from_body) const {
    return world_from_body * tip_in_body_mm;
  }
};

// The rows of one body of a bodies.csv in file order, leaving out predicted rows
// (n_markers 0: a prediction is not a measurement) and rows whose markers fit the design
// worse than max_rmse_mm (a marker merged with another in a camera, or half hidden: its
// pose is off by ten times the usual, where a good fit is ~0.01 mm). InvalidArgument
// naming the bodies found when none is left.
constexpr double kDefaultMaxPoseRmseMm = 0.1;
Result<std::vector<StylusPose>> StylusPosesFromRows(const std::vector<BodyRow>& rows,
                                                    const std::string& body,
                                                    double max_rmse_mm = kDefaultMaxPoseRmseMm);

// The tip file: errors "file:line: key: reason"; unknown keys refused.
Result<StylusTip> ReadStylusTipYaml(const std::string& path);
std::string StylusTipYamlText(const StylusTip& tip);
// Written atomically (a temporary file renamed).
Status WriteStylusTipYaml(const std::string& path, const StylusTip& tip);

}  // namespace ocelli
