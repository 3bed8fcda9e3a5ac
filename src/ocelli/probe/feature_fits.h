// Geometric features fitted to touched points, as a coordinate measuring machine reports
// them: plane, sphere, cylinder, circle (in 3-D), each by orthogonal-distance least
// squares (the sum of squared distances of the points from the surface, ISO 10360-6's
// Gaussian fit) from an algebraic start, refined with Ceres where the fit is not closed
// form:
//
//   plane     closed form: the centroid and the direction of least spread (SVD);
//   sphere    algebraic start |x|^2 = 2 c.x + (r^2 - |c|^2) (linear), then LM on
//             |x - c| - r;
//   circle    the plane as above, the algebraic (Kasa) circle in it, then LM on both
//             (n.(x - c), |x - c - (n.(x - c)) n| - r) per point, n on the unit sphere;
//   cylinder  the axis direction searched over a hemisphere of directions (each: the
//             points projected along it, the Kasa circle), the best one refined by LM
//             on |(x - c) - ((x - c).a) a| - r, a on the unit sphere (Eberly's "Least
//             squares fitting of data by linear or quadratic structures" does the same
//             search).
//
// The points are the centres of the stylus's tip ball, so the fit is of the surface the
// centres lie on, tip_radius away from the part's. The part's surface is on the far side
// of the tip from the stylus: a plane moves by the tip radius away from the stylus; a
// sphere, cylinder or circle touched from outside (a ball, a shaft) is smaller by the tip
// radius, touched from inside (a bore) larger. The side is given or inferred from the
// touches' shaft directions (the stylus points away from the material).
//
// Residuals (rms, max, form) are the tip centres' orthogonal distances from the fitted
// centres' surface; the compensation moves the surface, not the residuals.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

enum class FeatureKind { kPlane, kSphere, kCylinder, kCircle };
const char* FeatureKindName(FeatureKind kind);
// "plane", "sphere", "cylinder", "circle".
Result<FeatureKind> ParseFeatureKind(const std::string& name);

// Where the stylus was for a sphere, cylinder or circle.
enum class StylusSide { kAuto, kOutside, kInside };
Result<StylusSide> ParseStylusSide(const std::string& name);  // auto, outside, inside

struct FeatureFitOptions {
  double tip_radius_mm = 0;  // 0: no compensation (the centres' surface)
  StylusSide side = StylusSide::kAuto;
  // Plane: a direction towards the stylus's side; zero: from the shaft directions.
  Eigen::Vector3d plane_stylus_side = Eigen::Vector3d::Zero();
  // Cylinder: axis directions tried for the start (spread over a hemisphere).
  int cylinder_directions = 2000;
  int max_iterations = 200;
  std::string Validate() const;
};

struct Feature {
  FeatureKind kind = FeatureKind::kPlane;
  // plane: the points' centroid projected onto it; sphere, circle: the centre; cylinder:
  // the axis point nearest the points' centroid. After compensation, mm.
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  // plane: the normal, towards the stylus; cylinder: the axis (unit, sign arbitrary);
  // circle: its plane's normal; sphere: zero.
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double radius_mm = 0;          // sphere, cylinder, circle: the part's (compensated)
  double centres_radius_mm = 0;  // the tip centres' fit, before compensation
  double compensation_mm = 0;    // signed: the surface moved by this along its normal
  bool stylus_outside = true;    // sphere, cylinder, circle: the side used
  double rms_mm = 0;             // the points' orthogonal distances: RMS
  double max_mm = 0;             // largest |distance|
  double form_mm = 0;            // largest minus smallest signed distance (flatness, ...)
  int points = 0;
  std::vector<double> residuals_mm;  // signed, per point
};

// InvalidArgument for bad options or too few points (plane 3, sphere 4, circle 3,
// cylinder 5); Degenerate when the points do not determine the feature (collinear for any,
// coplanar for a sphere: a spread across under 1 % of the spread along; the stylus side
// not inferable).
// `shaft_dirs`: per point (or empty), the stylus direction from the tip towards its body.
Result<Feature> FitFeature(FeatureKind kind, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Vector3d>& shaft_dirs,
                           const FeatureFitOptions& options = {});

// Distance and angle between two features as a CMM reports them, by their elements: a
// sphere is its centre (a point), a circle its centre and plane normal, a cylinder its
// axis (a line), a plane a plane. Distances: point-point, point-plane (along the plane's
// normal, signed towards the stylus side), point-line, line-line (closest approach),
// plane-plane and line-plane when (nearly, < 1 deg) parallel. Angles (deg, 0..90):
// between normals and axes; line-plane the line's angle to the plane.
struct FeatureRelation {
  std::optional<double> distance_mm;
  std::optional<double> angle_deg;
  std::string what;  // e.g. "point-plane"
};
FeatureRelation RelateFeatures(const Feature& a, const Feature& b);

}  // namespace ocelli
