// Point triangulation from N >= 2 views, and ray geometry.
//
// Camera-free on purpose: geometry sits below camera in the layer order, so this file
// works on normalised undistorted image coordinates (x/z, y/z) and poses, and its LM
// takes the projection as a callable. recon/triangulate.h binds it to Camera (distortion
// included) for pixels.
//
// Conventions: world in mm; P_i = [R_i | t_i] is cam_from_world as a 3x4 matrix, so a
// world point X projects to x_i ~ P_i X with x_i = (x/z, y/z, 1) normalised (K and the
// distortion already removed).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <span>

#include "ocelli/geometry/rigid3.h"
#include "ocelli/util/status.h"

namespace ocelli {

using Matrix34d = Eigen::Matrix<double, 3, 4>;
using Matrix23d = Eigen::Matrix<double, 2, 3>;

// Linear least-squares triangulation, Sangveraphunsiri et al. 2009, section 4.3 (Hartley &
// Zisserman, "Multiple View Geometry", 2nd ed., sec. 12.2): x_i cross (P_i X) = 0 gives two
// independent rows per view, x p3^T - p1^T and y p3^T - p2^T; X is the right singular
// vector of the stacked 2N x 4 matrix L with the smallest singular value (computed as
// the smallest eigenvector of the 4x4 L^T L, which is the same vector and needs no
// heap). "Normalised": the image points are already normalised coordinates, and the
// world is shifted to the mean camera centre and scaled by the mean centre distance,
// so the columns of L are of one order of magnitude.
//
// Degenerate (Status kDegenerate): fewer than 2 views, sizes that differ, a null space
// of dimension > 1 (all views from one centre), a solution at infinity (parallel rays),
// or a point behind any of the cameras.
Result<Eigen::Vector3d> TriangulateDlt(std::span<const Matrix34d> cam_from_world,
                                       std::span<const Eigen::Vector2d> xy_normalized);

// Levenberg-Marquardt on a 3-parameter point (Nocedal & Wright, "Numerical
// Optimization", sec. 10.3, with Marquardt's diagonal scaling). The residual function
//   bool residual(int view, const Eigen::Vector3d& X, Eigen::Vector2d* r, Matrix23d* J)
// returns r = projection(X) - measurement and J = d r / d X for one view, and false if X
// is not in front of that view's camera (the step is then rejected). Templated so the
// callable inlines; no heap allocation.
struct PointLmOptions {
  int max_iterations = 30;
  // Initial damping relative to the mean diagonal of J^T J.
  double initial_lambda = 1e-4;
  // Stop when the next step is below this, relative to |X| + 1 (mm for world points):
  // 1e-5 mm at 1 m, hundreds of times below the finest point's uncertainty (~0.005 mm
  // in the papers' rig). Gauss-Newton converges quadratically here, so that step, taken
  // without evaluating the views again, leaves an error of the order of its square; a
  // tighter tolerance only buys one more pass over every view.
  double step_tolerance = 1e-8;
  // Stop when the relative decrease of the cost is below this.
  double cost_tolerance = 1e-14;
  std::string Validate() const;
  bool operator==(const PointLmOptions&) const = default;
};

struct PointLmSummary {
  double initial_cost = 0;  // 0.5 * sum |r|^2 at the start
  double final_cost = 0;
  int iterations = 0;      // steps computed (each but a final one below the tolerance costs a pass)
  bool converged = false;  // a tolerance was met (else max_iterations or no descent)
  // sum_i J_i^T J_i at the solution: the Fisher information times sigma^2.
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  // The view with the largest |r|^2 at the solution, and that |r|^2 (px^2 for pixels):
  // a caller rejecting outliers needs no second pass over the views.
  int worst_view = -1;
  double worst_sq_residual = 0;
};

template <typename ResidualFn>
bool RefinePointLm(int num_views, ResidualFn&& residual, const PointLmOptions& options,
                   Eigen::Vector3d* X, PointLmSummary* summary);

// (J^T J / sigma^2)^-1 from the information sum_i J_i^T J_i of the projection
// Jacobians (pixels per mm) and the 2-D noise sigma (px, per coordinate): the
// Cramer-Rao bound of the point, and the covariance of the LM estimate to first order.
// nullopt if the information is not positive definite.
std::optional<Eigen::Matrix3d> PointCovarianceFromInformation(const Eigen::Matrix3d& information,
                                                              double sigma_px);

// The papers' "intersection of a pair of vectors" (Bamrungthai & Sangveraphunsiri, section 6): the
// midpoint of the closest points of two rays. nullopt if the rays are parallel (sine of their angle
// below min_sin_angle) or the closest points lie behind either origin.
struct RayPairClosest {
  Eigen::Vector3d midpoint;
  double distance = 0;  // between the two closest points
  double s = 0, t = 0;  // ray parameters of the closest points (a.origin + s a.direction)
};
std::optional<RayPairClosest> ClosestPointsOfRays(const Ray3d& a, const Ray3d& b,
                                                  double min_sin_angle = 1e-9);
inline std::optional<Eigen::Vector3d> RayPairMidpoint(const Ray3d& a, const Ray3d& b,
                                                      double min_sin_angle = 1e-9) {
  const auto c = ClosestPointsOfRays(a, b, min_sin_angle);
  if (!c) return std::nullopt;
  return c->midpoint;
}

// Distance of p to the ray (a half-line: points behind the origin are measured to the
// origin). The direction must be of unit length.
inline double RayPointSquaredDistance(const Ray3d& ray, const Eigen::Vector3d& p) {
  const Eigen::Vector3d d = p - ray.origin;
  const double s = d.dot(ray.direction);
  if (s <= 0) return d.squaredNorm();
  return (d - s * ray.direction).squaredNorm();
}
inline double RayPointDistance(const Ray3d& ray, const Eigen::Vector3d& p) {
  return std::sqrt(RayPointSquaredDistance(ray, p));
}

// x with A x = b for a symmetric positive definite 3x3 A, by an unrolled LDL^T without
// pivoting (backward stable for such A): a few dozen flops where Eigen's pivoting LDLT
// costs several times that, and these solves run per LM step and per correspondence
// candidate. Not finite when A is singular (a zero pivot); a caller checks.
inline Eigen::Vector3d SolveSymmetric3(const Eigen::Matrix3d& A, const Eigen::Vector3d& b) {
  // One division per pivot (a zero pivot makes its reciprocal infinite, so the result
  // is not finite, as with dividing).
  const double d0 = A(0, 0), i0 = 1.0 / d0;
  const double l10 = A(1, 0) * i0, l20 = A(2, 0) * i0;
  const double d1 = A(1, 1) - l10 * l10 * d0, i1 = 1.0 / d1;
  const double l21 = (A(2, 1) - l20 * l10 * d0) * i1;
  const double d2 = A(2, 2) - l20 * l20 * d0 - l21 * l21 * d1;
  const double y0 = b(0);
  const double y1 = b(1) - l10 * y0;
  const double y2 = b(2) - l20 * y0 - l21 * y1;
  const double x2 = y2 / d2;
  const double x1 = y1 * i1 - l21 * x2;
  const double x0 = y0 * i0 - l10 * x1 - l20 * x2;
  return Eigen::Vector3d(x0, x1, x2);
}

// The point nearest to a set of rays (as lines) in least squares, accumulated one ray at
// a time: sum_i (I - d_i d_i^T) X = sum_i (I - d_i d_i^T) o_i (unit directions d_i).
// Positive definite once two rays are apart; Solve is then the point.
struct RayLeastSquares {
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  void Add(const Ray3d& ray) {
    const Eigen::Vector3d& d = ray.direction;
    normal.noalias() -= d * d.transpose();
    normal.diagonal().array() += 1.0;
    rhs += ray.origin - d * d.dot(ray.origin);  // (I - d d^T) o without forming the matrix
  }
  void Clear() {
    normal.setZero();
    rhs.setZero();
  }
  Eigen::Vector3d Solve() const { return SolveSymmetric3(normal, rhs); }
};

// ---------------------------------------------------------------------------------
// Implementation of the template.

template <typename ResidualFn>
bool RefinePointLm(int num_views, ResidualFn&& residual, const PointLmOptions& options,
                   Eigen::Vector3d* X, PointLmSummary* summary) {
  // The normal equations at one point: J^T J, J^T r, the cost and the worst view.
  struct Linearization {
    Eigen::Matrix3d jtj;
    Eigen::Vector3d jtr;
    double cost;
    int worst_view;
    double worst_sq;
  };
  // false if x is behind a camera.
  auto linearize = [&](const Eigen::Vector3d& x, Linearization* l) {
    // The six distinct entries of the symmetric J^T J, written out: a pass over the
    // views is most of a triangulation's time, and the full product does half again
    // the work.
    double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
    l->jtr.setZero();
    l->cost = 0;
    l->worst_view = -1;
    l->worst_sq = -1;
    Eigen::Vector2d r;
    Matrix23d J;
    for (int i = 0; i < num_views; ++i) {
      if (!residual(i, x, &r, &J)) return false;
      a00 += J(0, 0) * J(0, 0) + J(1, 0) * J(1, 0);
      a01 += J(0, 0) * J(0, 1) + J(1, 0) * J(1, 1);
      a02 += J(0, 0) * J(0, 2) + J(1, 0) * J(1, 2);
      a11 += J(0, 1) * J(0, 1) + J(1, 1) * J(1, 1);
      a12 += J(0, 1) * J(0, 2) + J(1, 1) * J(1, 2);
      a22 += J(0, 2) * J(0, 2) + J(1, 2) * J(1, 2);
      l->jtr.noalias() += J.transpose() * r;
      const double e2 = r.squaredNorm();
      l->cost += 0.5 * e2;
      if (e2 > l->worst_sq) {
        l->worst_sq = e2;
        l->worst_view = i;
      }
    }
    l->jtj << a00, a01, a02, a01, a11, a12, a02, a12, a22;
    return true;
  };

  Eigen::Vector3d x = *X;
  Linearization at, trial;
  *summary = PointLmSummary{};
  if (!linearize(x, &at)) return false;
  summary->initial_cost = at.cost;
  double cost = at.cost;
  double lambda = options.initial_lambda * at.jtj.trace() / 3.0;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    Eigen::Matrix3d a = at.jtj;
    a.diagonal() += lambda * at.jtj.diagonal().cwiseMax(1e-12 * at.jtj.trace());
    const Eigen::Vector3d step = SolveSymmetric3(a, -at.jtr);
    if (!step.allFinite()) break;
    if (step.norm() < options.step_tolerance * (x.norm() + 1.0)) {
      // Below the tolerance: taken without another pass over the views. The cost is the
      // local model's, exact to second order in a step this small; the information and
      // the worst view stay those of the last pass, within the tolerance of x.
      x += step;
      cost = std::max(0.0, at.cost + at.jtr.dot(step) + 0.5 * step.dot(at.jtj * step));
      summary->converged = true;
      ++it;
      break;
    }
    const Eigen::Vector3d x_new = x + step;
    if (linearize(x_new, &trial) && trial.cost <= at.cost) {
      const double decrease = at.cost - trial.cost;
      x = x_new;
      at = trial;
      cost = at.cost;
      lambda = std::max(lambda * (1.0 / 3.0), 1e-20);
      if (decrease <= options.cost_tolerance * at.cost) {
        summary->converged = true;
        ++it;
        break;
      }
    } else {
      lambda *= 4.0;
    }
  }
  *X = x;
  summary->final_cost = cost;
  summary->iterations = it;
  summary->information = at.jtj;
  summary->worst_view = at.worst_view;
  summary->worst_sq_residual = std::max(0.0, at.worst_sq);
  return true;
}

}  // namespace ocelli
