#include "ocelli/detect/ellipse_fit.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>

namespace ocelli {

std::optional<Ellipse> FitEllipse(const std::vector<Eigen::Vector2d>& points) {
  const int n = static_cast<int>(points.size());
  if (n < 6) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= n;
  double scale = 0;
  for (const auto& p : points) scale += (p - mean).norm();
  scale /= n;
  if (scale <= 0) return std::nullopt;
  // Scatter matrices of the quadratic part [x^2, xy, y^2] and the linear part [x, y, 1].
  Eigen::Matrix3d s1 = Eigen::Matrix3d::Zero(), s2 = Eigen::Matrix3d::Zero(),
                  s3 = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d q = (p - mean) / scale;
    const Eigen::Vector3d d1(q.x() * q.x(), q.x() * q.y(), q.y() * q.y());
    const Eigen::Vector3d d2(q.x(), q.y(), 1.0);
    s1 += d1 * d1.transpose();
    s2 += d1 * d2.transpose();
    s3 += d2 * d2.transpose();
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(s3);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::Matrix3d t = -lu.solve(s2.transpose());
  const Eigen::Matrix3d m = s1 + s2 * t;
  // Premultiply by the inverse of the constraint matrix C1 = [[0,0,2],[0,-1,0],[2,0,0]].
  Eigen::Matrix3d mc;
  mc.row(0) = m.row(2) / 2.0;
  mc.row(1) = -m.row(1);
  mc.row(2) = m.row(0) / 2.0;
  Eigen::EigenSolver<Eigen::Matrix3d> es(mc);
  if (es.info() != Eigen::Success) return std::nullopt;
  int best = -1;
  double best_cond = 0;
  Eigen::Vector3d a1;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3cd v = es.eigenvectors().col(k);
    if (std::abs(v.imag().norm()) > 1e-9 * v.norm()) continue;
    const Eigen::Vector3d vr = v.real();
    const double cond = 4 * vr(0) * vr(2) - vr(1) * vr(1);
    if (cond > 0 && (best < 0 || cond > best_cond)) {
      best = k;
      best_cond = cond;
      a1 = vr;
    }
  }
  if (best < 0) return std::nullopt;
  const Eigen::Vector3d a2 = t * a1;
  const double A = a1(0), B = a1(1), C = a1(2), D = a2(0), E = a2(1), F = a2(2);
  // Centre: gradient of the conic vanishes.
  Eigen::Matrix2d q;
  q << 2 * A, B, B, 2 * C;
  const double det = q.determinant();
  if (std::abs(det) < 1e-300) return std::nullopt;
  const Eigen::Vector2d c = q.inverse() * Eigen::Vector2d(-D, -E);
  const double f0 =
      A * c.x() * c.x() + B * c.x() * c.y() + C * c.y() * c.y() + D * c.x() + E * c.y() + F;
  Eigen::Matrix2d s;
  s << A, B / 2, B / 2, C;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> se(s);
  const Eigen::Vector2d mu = se.eigenvalues();
  const double ax0 = -f0 / mu(0), ax1 = -f0 / mu(1);
  if (!(ax0 > 0) || !(ax1 > 0)) return std::nullopt;
  Ellipse e;
  e.center = mean + scale * c;
  // The smaller eigenvalue belongs to the major axis.
  const double l_major = std::sqrt(std::max(ax0, ax1)), l_minor = std::sqrt(std::min(ax0, ax1));
  e.semi_major = scale * l_major;
  e.semi_minor = scale * l_minor;
  const Eigen::Vector2d major_dir =
      ax0 >= ax1 ? se.eigenvectors().col(0) : se.eigenvectors().col(1);
  e.angle_rad = std::atan2(major_dir.y(), major_dir.x());
  return e;
}

std::optional<Circle> FitCircle(const std::vector<Eigen::Vector2d>& points, int iterations) {
  const int n = static_cast<int>(points.size());
  if (n < 3) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= n;
  // Kasa: x^2 + y^2 + a x + b y + c = 0, linear least squares (centred coordinates).
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d q = p - mean;
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    ata += row * row.transpose();
    atb += row * (-(q.squaredNorm()));
  }
  Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d sol = ldlt.solve(atb);
  Eigen::Vector2d c(-sol(0) / 2, -sol(1) / 2);
  double r2 = c.squaredNorm() - sol(2);
  if (!(r2 > 0) || !std::isfinite(r2)) return std::nullopt;
  double r = std::sqrt(r2);
  // Gauss-Newton on the geometric distances.
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const auto& p : points) {
      const Eigen::Vector2d d = (p - mean) - c;
      const double dist = d.norm();
      if (dist < 1e-12) continue;
      const Eigen::Vector3d j(-d.x() / dist, -d.y() / dist, -1.0);
      const double res = dist - r;
      jtj += j * j.transpose();
      jtr += j * res;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) break;
    c += step.head<2>();
    r += step(2);
    if (step.norm() < 1e-12) break;
  }
  double ss = 0;
  for (const auto& p : points) {
    const double res = ((p - mean) - c).norm() - r;
    ss += res * res;
  }
  Circle out;
  out.center = mean + c;
  out.radius = r;
  out.rms_residual = std::sqrt(ss / n);
  if (!(r > 0) || !out.center.allFinite()) return std::nullopt;
  return out;
}

}  // namespace ocelli
