#include "ocelli/geometry/triangulation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <sstream>

namespace ocelli {

std::string PointLmOptions::Validate() const {
  if (max_iterations < 1) return "max_iterations must be >= 1";
  if (!(initial_lambda > 0)) return "initial_lambda must be > 0";
  if (!(step_tolerance >= 0)) return "step_tolerance must be >= 0";
  if (!(cost_tolerance >= 0)) return "cost_tolerance must be >= 0";
  return "";
}

Result<Eigen::Vector3d> TriangulateDlt(std::span<const Matrix34d> cam_from_world,
                                       std::span<const Eigen::Vector2d> xy_normalized) {
  const int n = static_cast<int>(cam_from_world.size());
  if (n != static_cast<int>(xy_normalized.size())) {
    return Status::InvalidArgument("TriangulateDlt: poses and points differ in number");
  }
  if (n < 2) return Status::Degenerate("TriangulateDlt: needs at least 2 views");

  // World normalisation X = c + s X': the mean camera centre and mean centre distance.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Matrix34d& P : cam_from_world) {
    c -= P.leftCols<3>().transpose() * P.col(3);
  }
  c /= n;
  double s = 0;
  for (const Matrix34d& P : cam_from_world) {
    s += (-P.leftCols<3>().transpose() * P.col(3) - c).norm();
  }
  s /= n;
  if (!(s > 0)) s = 1.0;  // all centres equal: caught below as a 2-D null space
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() *= s;
  T.topRightCorner<3, 1>() = c;

  Eigen::Matrix4d ltl = Eigen::Matrix4d::Zero();
  for (int i = 0; i < n; ++i) {
    const Matrix34d P = cam_from_world[i] * T;
    const Eigen::Vector2d& xy = xy_normalized[i];
    Eigen::RowVector4d r1 = xy.x() * P.row(2) - P.row(0);
    Eigen::RowVector4d r2 = xy.y() * P.row(2) - P.row(1);
    ltl.noalias() += r1.transpose() * r1;
    ltl.noalias() += r2.transpose() * r2;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(ltl);
  if (eig.info() != Eigen::Success) return Status::Degenerate("TriangulateDlt: no eigenvectors");
  const Eigen::Vector4d ev = eig.eigenvalues();  // ascending
  // The second smallest singular value must stand clear of zero, else the null space is
  // (numerically) two-dimensional: one centre, or a single ray repeated.
  if (!(ev(1) > 1e-14 * ev(3))) {
    return Status::Degenerate("TriangulateDlt: rank deficient (views share one ray)");
  }
  const Eigen::Vector4d Xh = eig.eigenvectors().col(0);
  // |w| small against |X'| means a point (nearly) at infinity: parallel rays.
  if (std::abs(Xh(3)) < 1e-9 * Xh.head<3>().norm()) {
    return Status::Degenerate("TriangulateDlt: point at infinity (parallel rays)");
  }
  const Eigen::Vector3d X = c + s * (Xh.head<3>() / Xh(3));
  for (int i = 0; i < n; ++i) {
    const double z = cam_from_world[i].row(2).head<3>().dot(X) + cam_from_world[i](2, 3);
    if (!(z > 0)) {
      std::ostringstream os;
      os << "TriangulateDlt: point behind camera " << i << " (depth " << z << ")";
      return Status::Degenerate(os.str());
    }
  }
  return X;
}

std::optional<Eigen::Matrix3d> PointCovarianceFromInformation(const Eigen::Matrix3d& information,
                                                              double sigma_px) {
  Eigen::LLT<Eigen::Matrix3d> llt(information);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Eigen::Matrix3d cov = llt.solve(Eigen::Matrix3d::Identity()) * (sigma_px * sigma_px);
  if (!cov.allFinite()) return std::nullopt;
  return cov;
}

std::optional<RayPairClosest> ClosestPointsOfRays(const Ray3d& a, const Ray3d& b,
                                                  double min_sin_angle) {
  // Minimise |a.o + s a.d - b.o - t b.d|^2 over the lines (unit directions):
  // [1 -k; k -1] [s; t] = [-w.a; -w.b] with k = a.d . b.d, w = a.o - b.o.
  const Eigen::Vector3d w = a.origin - b.origin;
  const double k = a.direction.dot(b.direction);
  const double den = 1.0 - k * k;  // sin^2 of the angle
  if (!(den > min_sin_angle * min_sin_angle)) return std::nullopt;
  const double da = a.direction.dot(w);
  const double db = b.direction.dot(w);
  RayPairClosest r;
  r.s = (k * db - da) / den;
  r.t = (db - k * da) / den;
  if (!(r.s > 0) || !(r.t > 0)) return std::nullopt;
  const Eigen::Vector3d pa = a.origin + r.s * a.direction;
  const Eigen::Vector3d pb = b.origin + r.t * b.direction;
  r.midpoint = 0.5 * (pa + pb);
  r.distance = (pa - pb).norm();
  return r;
}

}  // namespace ocelli
