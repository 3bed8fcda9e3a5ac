// The simulated touch-probe stylus and its scenarios (docs/probe.md): a rigid body of 4
// markers (16 mm spheres) on a head, a shaft down to a ball tip that the cameras do not
// see (it is not retro-reflective), and the scenarios that use it, each with the truth a
// test scores against.
//
//   stylus-pivot      the tip held at a fixed point while the stylus, tilted 30 deg from
//                     vertical, turns about the vertical and rocks +-25 deg (10 s).
//   stylus-sphere-50  a reference sphere of 50 mm diameter (radius 25 mm): 12 touches
//                     (the top, 5 at 30 deg and 6 at 55 deg from it), each approached
//                     along the normal from 6 mm out at 40 mm/s, dwelt on for 0.8 s and
//                     left the same way, the stylus tilted 15 deg and turning slowly
//                     about the vertical through its tip (so every touch has its own
//                     orientation).
//   stylus-plane      a plane tilted 10 deg about x: 9 touches on a 3 x 3 grid 40 mm
//                     apart, approached the same way.
//   stylus-cylinder-40  a cylinder of 40 mm diameter along x: 15 touches, 5 across its
//                     top (-60 to 60 deg) at each of 3 places 40 mm apart along it.
//
// The body frame: origin at marker 0, the shaft along -z, the tip ball's centre at
// (0, 0, -120) mm, its radius 3 mm. The papers' rig (four cameras at 1.2 m) looks at the
// head, 100-200 mm above the tip.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "ocelli/sim/scenario.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct StylusTruth {
  std::string body = "stylus";
  std::vector<Eigen::Vector3d> markers_in_body_mm;
  Eigen::Vector3d tip_in_body_mm = Eigen::Vector3d::Zero();
  double tip_radius_mm = 0;
  // stylus-pivot: where the tip is held.
  Eigen::Vector3d pivot_in_world_mm = Eigen::Vector3d::Zero();
  // The touched artefact: "" (none), "sphere" or "plane".
  std::string artefact;
  Eigen::Vector3d artefact_point_mm = Eigen::Vector3d::Zero();  // sphere centre; on the plane
  Eigen::Vector3d artefact_normal = Eigen::Vector3d::UnitZ();   // plane: towards the stylus
  double artefact_radius_mm = 0;                                // sphere
  // The tip ball's centre at each touch (on the artefact, offset by the tip radius), and
  // the [start, end] of each dwell in scenario time, s.
  std::vector<Eigen::Vector3d> touch_tips_mm;
  std::vector<std::pair<double, double>> dwells_s;
};

struct StylusScenario {
  Scenario scenario;
  StylusTruth truth;
};

std::vector<std::string> StylusScenarioNames();
// By name (without "builtin:"); NotFound if it is not a stylus scenario.
Result<StylusScenario> BuildStylusScenario(const std::string& name);

}  // namespace ocelli
