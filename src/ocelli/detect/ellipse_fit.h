// Least-squares fits of conics to 2-D points, used by the detectors' sub-pixel stages.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

namespace ocelli {

struct Ellipse {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double semi_major = 0;
  double semi_minor = 0;
  double angle_rad = 0;  // of the major axis from +u towards +v
};

// Direct least-squares ellipse fit (Fitzgibbon, Pilu & Fisher, PAMI 1999) in the
// numerically stable form of Halir & Flusser (1998). Points are centred and scaled
// first. nullopt with fewer than 6 points or when the best conic is not an ellipse.
std::optional<Ellipse> FitEllipse(const std::vector<Eigen::Vector2d>& points);

struct Circle {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0;
  double rms_residual = 0;  // of the geometric distances |p - c| - r
};

// Geometric least-squares circle: algebraic (Kasa) start, then Gauss-Newton on
// sum (|p_i - c| - r)^2. nullopt with fewer than 3 points or collinear points.
std::optional<Circle> FitCircle(const std::vector<Eigen::Vector2d>& points, int iterations = 10);

}  // namespace ocelli
