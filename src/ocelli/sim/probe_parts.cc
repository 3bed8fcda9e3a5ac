#include "ocelli/sim/probe_parts.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace ocelli {
namespace {

// Saddle: the surface point q whose offset by r along the normal lies above (x, y).
Eigen::Vector3d SaddleContact(double x, double y, double r, double a) {
  double qx = x, qy = y;
  Eigen::Vector3d n;
  for (int it = 0; it < 50; ++it) {
    n = Eigen::Vector3d(-qx / a, qy / a, 1).normalized();
    const double nx = x - r * n.x(), ny = y - r * n.y();
    const bool done = std::abs(nx - qx) < 1e-13 && std::abs(ny - qy) < 1e-13;
    qx = nx;
    qy = ny;
    if (done) break;
  }
  return Eigen::Vector3d(qx, qy, (qx * qx - qy * qy) / (2 * a));
}

}  // namespace

double ProbePart::DistanceMm(const Eigen::Vector3d& p) const {
  switch (kind) {
    case Kind::kPlane:
      return std::abs(p.z());
    case Kind::kCylinder:
      return std::abs(std::hypot(p.y(), p.z() + cylinder_radius_mm) - cylinder_radius_mm);
    case Kind::kSphereCap:
      return std::abs((p - Eigen::Vector3d(0, 0, -sphere_radius_mm)).norm() - sphere_radius_mm);
    case Kind::kSaddle: {
      // The nearest surface point: Newton on the foot point's two coordinates.
      const double a = saddle_scale_mm;
      Eigen::Vector2d q(p.x(), p.y());
      for (int it = 0; it < 30; ++it) {
        // f(q) = (s(q) - p) . ds/dqx, (s(q) - p) . ds/dqy = 0, s(q) = (qx, qy, h(q)).
        const double h = (q.x() * q.x() - q.y() * q.y()) / (2 * a);
        const Eigen::Vector3d s(q.x(), q.y(), h), tx(1, 0, q.x() / a), ty(0, 1, -q.y() / a);
        const Eigen::Vector3d d = s - p;
        const Eigen::Vector2d f(d.dot(tx), d.dot(ty));
        Eigen::Matrix2d j;
        j << tx.dot(tx) + d.z() / a, tx.dot(ty), ty.dot(tx), ty.dot(ty) - d.z() / a;
        const Eigen::Vector2d step = j.partialPivLu().solve(-f);
        q += step;
        if (step.norm() < 1e-12) break;
      }
      const double h = (q.x() * q.x() - q.y() * q.y()) / (2 * a);
      return (Eigen::Vector3d(q.x(), q.y(), h) - p).norm();
    }
    case Kind::kStep: {
      // The profile in (x, z): the floor x < 0 at z = 0, the wall x = 0 up to H, the top.
      const double x = p.x(), z = p.z(), hgt = step_height_mm;
      const double floor = x <= 0 ? std::abs(z) : std::hypot(x, z);
      const double top = x >= 0 ? std::abs(z - hgt) : std::hypot(x, z - hgt);
      const double wall = std::hypot(x, z < 0 ? z : (z > hgt ? z - hgt : 0.0));
      return std::min({floor, top, wall});
    }
  }
  return 0;
}

Eigen::Vector3d ProbePart::ProbeCentre(double x, double y, double r) const {
  switch (kind) {
    case Kind::kPlane:
      return {x, y, r};
    case Kind::kCylinder: {
      const double rc = cylinder_radius_mm + r;
      return {x, y, std::sqrt(std::max(0.0, rc * rc - y * y)) - cylinder_radius_mm};
    }
    case Kind::kSphereCap: {
      const double rs = sphere_radius_mm + r;
      return {x, y, std::sqrt(std::max(0.0, rs * rs - x * x - y * y)) - sphere_radius_mm};
    }
    case Kind::kSaddle: {
      const Eigen::Vector3d q = SaddleContact(x, y, r, saddle_scale_mm);
      const Eigen::Vector3d n =
          Eigen::Vector3d(-q.x() / saddle_scale_mm, q.y() / saddle_scale_mm, 1).normalized();
      return q + r * n;
    }
    case Kind::kStep: {
      const double hgt = step_height_mm;
      if (x >= 0) return {x, y, hgt + r};
      if (x >= -r) return {x, y, hgt + std::sqrt(r * r - x * x)};  // rolling over the edge
      return {x, y, r};
    }
  }
  return {x, y, r};
}

std::vector<Eigen::Vector3d> ProbePart::Stroke(double y, double x0, double x1, double r,
                                               double step_mm) const {
  std::vector<Eigen::Vector3d> out;
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(x1 - x0) / step_mm)));
  for (int i = 0; i <= n; ++i) {
    const double x = x0 + (x1 - x0) * i / n;
    const Eigen::Vector3d c = ProbeCentre(x, y, r);
    // The step: between the floor (x < -r) and the edge (x >= -r) the sphere climbs the
    // wall with its centre at x = -r.
    if (kind == Kind::kStep && !out.empty()) {
      const Eigen::Vector3d prev = out.back();
      const bool crossing = (prev.x() < -r) != (c.x() < -r);
      if (crossing) {
        const double lo = r, hi = step_height_mm;
        const int m = std::max(1, static_cast<int>(std::ceil((hi - lo) / step_mm)));
        for (int k = 0; k <= m; ++k) {
          const double z = prev.x() < -r ? lo + (hi - lo) * k / m : hi - (hi - lo) * k / m;
          out.emplace_back(-r, y, z);
        }
      }
    }
    out.push_back(c);
  }
  return out;
}

std::vector<std::string> ProbePartNames() {
  return {"probe-plane", "probe-cylinder", "probe-sphere-cap", "probe-saddle", "probe-step"};
}

Result<ProbePart> ProbePartByName(const std::string& spec) {
  const std::string name = spec.rfind("builtin:", 0) == 0 ? spec.substr(8) : spec;
  ProbePart p;
  p.name = name;
  if (name == "probe-plane") {
    p.kind = ProbePart::Kind::kPlane;
  } else if (name == "probe-cylinder") {
    p.kind = ProbePart::Kind::kCylinder;
  } else if (name == "probe-sphere-cap") {
    p.kind = ProbePart::Kind::kSphereCap;
  } else if (name == "probe-saddle") {
    p.kind = ProbePart::Kind::kSaddle;
  } else if (name == "probe-step") {
    p.kind = ProbePart::Kind::kStep;
  } else {
    return Status::NotFound("no probe part '" + spec +
                            "' (probe-plane, probe-cylinder, probe-sphere-cap, probe-saddle, "
                            "probe-step)");
  }
  return p;
}

}  // namespace ocelli
