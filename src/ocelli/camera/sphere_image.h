// The image of a sphere through a camera model, and its inverse (sphere-centre
// correction): from the centre of a sphere's image to the image of its centre.
//
// Why: the rays tangent to a sphere form a circular cone around the ray to its centre
// (half-angle alpha = asin(R / D)). Cut by the image plane off the optical axis, that
// cone is an ellipse whose centre lies farther out than the projection of the sphere's
// centre, by about f tan(phi) sec^2(phi) alpha^2 pixels at field angle phi: for the
// papers' rig (640x480, f = 1190 px, a 20 mm sphere at 1.2 m, image corner) about
// 0.03 px, for a marker imaged 25 px wide about 0.2 px. Every detector measures the blob
// (its area centroid, or the centre of a fitted circle/ellipse); triangulation needs
// the image of the centre.
//
// How (exact, distortion included): the forward model maps the unknowns (u, v, alpha)
// — the distorted pixel of the cone's axis and the cone's half-angle — to the
// silhouette the detector measures: the boundary rays
//   d(t) = cos(alpha) a + sin(alpha) (cos t e1 + sin t e2),  a = axis through (u, v),
// are projected through the camera model and the area centroid and area-equivalent
// radius of the closed curve are integrated with Green's theorem. The integrands are
// smooth and periodic in t, so the trapezoidal rule converges exponentially (16
// samples reach 1e-12 px); the curve's derivative comes from autodiff (ceres::Jet)
// through the model. Newton's method then solves model(u, v, alpha) = measured
// (centroid, radius): 3 equations, 3 unknowns. The measured radius only fixes alpha,
// to which the correction is quadratically insensitive (a 5 % radius error changes a
// 0.03 px correction by 0.003 px).
//
// The silhouette centroid is what BlobDetector's weighted centroid measures (an
// anti-aliased disc's intensity centroid is its area centroid). An ellipse or circle
// fit measures the curve's centre, which differs from the area centroid only by
// distortion's third-order terms over the blob (far below 0.001 px on mild lenses).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct SphereCenterOptions {
  // Samples of the silhouette boundary for the Green integrals (trapezoidal rule). The
  // integrands are smooth and periodic, so few suffice: 16 give what 256 give to 1e-12 px
  // on the papers' lens and on a strongly distorted one (k1 = -0.35), for spheres imaged
  // 10-40 px in radius anywhere in the image (detect_test).
  int boundary_samples = 16;
  // Newton iterations and the step size (pixels) that ends them.
  int max_iterations = 20;
  double tolerance_px = 1e-9;
  // The chord iteration (2-3 evaluations of the forward model) with Newton as its
  // fallback, or Newton with a numeric Jacobian alone (7 evaluations a step; the
  // benchmarks' baseline). Both solve the same equations to the same tolerance.
  bool chord_first = true;

  void Check() const;
};

// The silhouette of a sphere in a camera, as a detector measures it.
struct SphereSilhouette {
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();  // area centroid, distorted pixels
  double radius_px = 0;                                   // sqrt(area / pi)
};

// Forward model from the sphere itself (centre in camera coordinates, mm). nullopt if
// the sphere is not entirely in front of the camera.
std::optional<SphereSilhouette> ProjectSphereSilhouette(const Camera& camera,
                                                        const Eigen::Vector3d& center_in_cam,
                                                        double radius_mm,
                                                        const SphereCenterOptions& options = {});

struct SphereCenterResult {
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();  // projection of the sphere's centre
  double distance_mm = 0;  // camera centre to sphere centre, R / sin(alpha)
  double half_angle_rad = 0;
  int iterations = 0;
  bool newton = false;  // the chord iteration did not converge and Newton did
};

// Inverse: the projection of the centre of a sphere of radius sphere_radius_mm whose
// silhouette has the given centroid and radius. kDegenerate if Newton does not
// converge (a silhouette no sphere in front of the camera can make).
Result<SphereCenterResult> CorrectSphereCenter(const Camera& camera, double sphere_radius_mm,
                                               const Eigen::Vector2d& centroid_px, double radius_px,
                                               const SphereCenterOptions& options = {});

// The same correction, tabulated over one camera's image for the live path. The offset
// (projected centre - silhouette centroid) is a smooth function of where the blob is
// and even in its size: offset = a(u, v) r^2 + b(u, v) r^4 (r the blob's radius; the
// r^6 term is ~alpha^2 = 1e-4 of the rest). a and b are solved exactly (CorrectSphereCenter
// at two radii) at the nodes of a grid of cell_px cells, each node when a blob first
// needs it, and interpolated bilinearly between them: a lookup and a few multiplies
// where the exact solve takes several microseconds. It agrees with the exact solve to
// ~1e-5 px (camera_test), far below any detector's noise. Blobs larger than
// max_radius_px, and cells with a node where the exact solve fails (a lens folding
// over at the image corner), are solved exactly instead.
class SphereCenterTable {
 public:
  static constexpr double kCellPx = 16;
  static constexpr double kMaxRadiusPx = 40;

  explicit SphereCenterTable(const Camera& camera, const SphereCenterOptions& options = {});

  // The projection of the centre of a sphere whose silhouette has this centroid and
  // radius. kDegenerate as CorrectSphereCenter.
  Result<Eigen::Vector2d> Correct(const Eigen::Vector2d& centroid_px, double radius_px);

  // Nodes solved so far (each costs two exact solves).
  int nodes_solved() const { return nodes_solved_; }

 private:
  struct Node {
    int8_t state = 0;  // 0 not solved yet, 1 solved, -1 the exact solve failed there
    Eigen::Vector2d a = Eigen::Vector2d::Zero(), b = Eigen::Vector2d::Zero();
  };
  const Node& NodeAt(int i, int j);

  Camera camera_;
  SphereCenterOptions options_;
  int nx_ = 0, ny_ = 0;  // nodes per row and per column
  std::vector<Node> nodes_;
  int nodes_solved_ = 0;
};

}  // namespace ocelli
