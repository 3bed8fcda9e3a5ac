// The parts of the sliding-sphere probe scenarios (the papers' reverse-engineering
// application): known surfaces over a square patch around the world origin, the probe's
// sphere resting on them from above (+z, where the cameras are), and the strokes it is
// slid in. The scenario's truth for `ocelli surface mesh --part` is the part itself.
//
//   probe-plane        z = 0
//   probe-cylinder     a cylinder of radius 60 mm along x, its top line at z = 0
//   probe-sphere-cap   a sphere of radius 80 mm, its top at z = 0
//   probe-saddle       z = (x^2 - y^2) / 400 mm (principal radii 200 mm at the origin)
//   probe-step         z = 0 for x < 0, z = 20 mm for x >= 0 (a vertical wall at x = 0)
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct ProbePart {
  enum class Kind { kPlane, kCylinder, kSphereCap, kSaddle, kStep };
  Kind kind = Kind::kPlane;
  std::string name;          // probe-plane, ...
  double half_size_mm = 40;  // the patch the strokes cover: |x|, |y| <= half_size
  double cylinder_radius_mm = 60;
  double sphere_radius_mm = 80;
  double saddle_scale_mm = 200;  // z = (x^2 - y^2) / (2 scale)
  double step_height_mm = 20;

  // Distance of p from the part's surface (mm, unsigned).
  double DistanceMm(const Eigen::Vector3d& p) const;
  // Where the centre of a probe sphere of radius r is when it rests on the part above
  // (x, y): the part's surface offset by r. For the step this is a function of x with a
  // vertical piece (the sphere climbing the wall); CentreProfile gives the stroke along x.
  Eigen::Vector3d ProbeCentre(double x, double y, double r) const;
  // The centre along a stroke at y from x0 to x1, a waypoint every `step_mm` (and the
  // step's climb up the wall in the same steps).
  std::vector<Eigen::Vector3d> Stroke(double y, double x0, double x1, double r,
                                      double step_mm) const;
};

std::vector<std::string> ProbePartNames();
// By scenario name (probe-plane, ..., with or without "builtin:").
Result<ProbePart> ProbePartByName(const std::string& name);

}  // namespace ocelli
