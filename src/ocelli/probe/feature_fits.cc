#include "ocelli/probe/feature_fits.h"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180.0;
// The mean radial (or normal) component of the shafts must be this large to tell a side.
constexpr double kMinSideCosine = 0.2;
constexpr double kMinRelativeSpread = 0.01;

struct PlaneFit {
  Eigen::Vector3d centroid, normal;
  Eigen::Vector3d singular_values;
};

PlaneFit FitPlaneSvd(const std::vector<Eigen::Vector3d>& p) {
  PlaneFit f;
  f.centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : p) f.centroid += x;
  f.centroid /= static_cast<double>(p.size());
  Eigen::MatrixXd D(p.size(), 3);
  for (size_t i = 0; i < p.size(); ++i) D.row(i) = (p[i] - f.centroid).transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(D, Eigen::ComputeThinV);
  f.normal = svd.matrixV().col(2);
  f.singular_values = svd.singularValues();
  return f;
}

// Two unit vectors completing `n` to a right-handed basis.
void Basis(const Eigen::Vector3d& n, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *u = n.cross(a).normalized();
  *v = n.cross(*u);
}

// Kasa's algebraic circle through 2-D points: |q|^2 = 2 c.q + (r^2 - |c|^2). False when
// the points are (nearly) collinear.
bool KasaCircle(const std::vector<Eigen::Vector2d>& q, Eigen::Vector2d* c, double* r,
                double* cost) {
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& x : q) m += x;
  m /= static_cast<double>(q.size());
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  for (const Eigen::Vector2d& x : q) {
    const Eigen::Vector2d d = x - m;  // centred for conditioning
    const Eigen::Vector3d a(2 * d.x(), 2 * d.y(), 1);
    AtA += a * a.transpose();
    Atb += a * d.squaredNorm();
  }
  Eigen::LDLT<Eigen::Matrix3d> ldlt(AtA);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return false;
  const Eigen::Vector3d s = ldlt.solve(Atb);
  const double r2 = s[2] + s.head<2>().squaredNorm();
  if (!(r2 > 0) || !s.allFinite()) return false;
  *c = m + s.head<2>();
  *r = std::sqrt(r2);
  if (cost) {
    double ss = 0;
    for (const Eigen::Vector2d& x : q) ss += std::pow((x - *c).norm() - *r, 2);
    *cost = ss;
  }
  return true;
}

struct SphereResidual {
  explicit SphereResidual(const Eigen::Vector3d& x) : x(x) {}
  template <typename T>
  bool operator()(const T* c, const T* r, T* res) const {
    const T dx = T(x[0]) - c[0], dy = T(x[1]) - c[1], dz = T(x[2]) - c[2];
    res[0] = sqrt(dx * dx + dy * dy + dz * dz) - r[0];
    return true;
  }
  Eigen::Vector3d x;
};

struct CylinderResidual {
  explicit CylinderResidual(const Eigen::Vector3d& x) : x(x) {}
  template <typename T>
  bool operator()(const T* c, const T* a, const T* r, T* res) const {
    const T d[3] = {T(x[0]) - c[0], T(x[1]) - c[1], T(x[2]) - c[2]};
    const T h = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    const T e[3] = {d[0] - h * a[0], d[1] - h * a[1], d[2] - h * a[2]};
    res[0] = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + T(1e-300)) - r[0];
    return true;
  }
  Eigen::Vector3d x;
};

struct CircleResidual {
  explicit CircleResidual(const Eigen::Vector3d& x) : x(x) {}
  template <typename T>
  bool operator()(const T* c, const T* n, const T* r, T* res) const {
    const T d[3] = {T(x[0]) - c[0], T(x[1]) - c[1], T(x[2]) - c[2]};
    const T h = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
    const T e[3] = {d[0] - h * n[0], d[1] - h * n[1], d[2] - h * n[2]};
    res[0] = h;
    res[1] = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + T(1e-300)) - r[0];
    return true;
  }
  Eigen::Vector3d x;
};

void Solve(ceres::Problem* problem, int max_iterations) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = 1e-15;
  so.parameter_tolerance = 1e-15;
  so.gradient_tolerance = 1e-18;
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem, &summary);
}

// Fibonacci points on the upper hemisphere: near-uniform axis directions.
std::vector<Eigen::Vector3d> HemisphereDirections(int n) {
  std::vector<Eigen::Vector3d> d;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = (i + 0.5) / n;  // cos of the polar angle, (0, 1)
    const double s = std::sqrt(1 - z * z), phi = golden * i;
    d.emplace_back(s * std::cos(phi), s * std::sin(phi), z);
  }
  return d;
}

// The stylus side of a round feature: the shafts' mean component along the outward
// radial direction of each point (`radial`). nullopt when it does not tell.
std::optional<bool> OutsideFromShafts(const std::vector<Eigen::Vector3d>& radial,
                                      const std::vector<Eigen::Vector3d>& shafts) {
  if (shafts.size() != radial.size()) return std::nullopt;
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < radial.size(); ++i) {
    if (!(shafts[i].norm() > 0.5)) continue;
    sum += shafts[i].normalized().dot(radial[i]);
    ++n;
  }
  if (n == 0 || std::abs(sum / n) < kMinSideCosine) return std::nullopt;
  return sum > 0;
}

Status SideUnknown(const char* what) {
  return Status::Degenerate(std::string("cannot tell from the stylus directions whether it ") +
                            what + "; give the side (outside or inside)");
}

}  // namespace

const char* FeatureKindName(FeatureKind kind) {
  switch (kind) {
    case FeatureKind::kPlane:
      return "plane";
    case FeatureKind::kSphere:
      return "sphere";
    case FeatureKind::kCylinder:
      return "cylinder";
    case FeatureKind::kCircle:
      return "circle";
  }
  return "?";
}

Result<FeatureKind> ParseFeatureKind(const std::string& name) {
  for (FeatureKind k :
       {FeatureKind::kPlane, FeatureKind::kSphere, FeatureKind::kCylinder, FeatureKind::kCircle}) {
    if (name == FeatureKindName(k)) return k;
  }
  return Status::InvalidArgument("unknown feature '" + name +
                                 "' (plane, sphere, cylinder, circle)");
}

Result<StylusSide> ParseStylusSide(const std::string& name) {
  if (name == "auto") return StylusSide::kAuto;
  if (name == "outside") return StylusSide::kOutside;
  if (name == "inside") return StylusSide::kInside;
  return Status::InvalidArgument("unknown side '" + name + "' (auto, outside, inside)");
}

std::string FeatureFitOptions::Validate() const {
  if (!(tip_radius_mm >= 0 && std::isfinite(tip_radius_mm))) return "tip_radius_mm must be >= 0";
  if (!plane_stylus_side.allFinite()) return "plane_stylus_side must be finite";
  if (cylinder_directions < 10) return "cylinder_directions must be >= 10";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

Result<Feature> FitFeature(FeatureKind kind, const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Vector3d>& shafts, const FeatureFitOptions& o) {
  if (std::string e = o.Validate(); !e.empty()) return Status::InvalidArgument(e);
  const int need = kind == FeatureKind::kSphere ? 4 : kind == FeatureKind::kCylinder ? 5 : 3;
  const int n = static_cast<int>(points.size());
  if (n < need) {
    return Status::InvalidArgument(std::string("a ") + FeatureKindName(kind) + " needs at least " +
                                   std::to_string(need) + " points, got " + std::to_string(n));
  }
  for (const Eigen::Vector3d& p : points)
    if (!p.allFinite()) return Status::InvalidArgument("a point is not finite");
  if (!shafts.empty() && shafts.size() != points.size())
    return Status::InvalidArgument("one shaft direction per point (or none)");

  const PlaneFit plane = FitPlaneSvd(points);
  // A spread below 1 % of the largest counts as absent: touches along a line (or in a
  // plane, for a sphere) would leave the feature's tilt (or depth) to the noise.
  const double flat = kMinRelativeSpread * plane.singular_values[0];
  if (!(plane.singular_values[1] > flat))
    return Status::Degenerate("the points are (nearly) collinear: touch across the feature too");

  Feature f;
  f.kind = kind;
  f.points = n;
  const bool compensate = o.tip_radius_mm > 0;
  switch (kind) {
    case FeatureKind::kPlane: {
      f.point = plane.centroid;
      f.direction = plane.normal;
      Eigen::Vector3d side = o.plane_stylus_side;
      if (side.isZero() && compensate) {
        for (const Eigen::Vector3d& s : shafts)
          if (s.norm() > 0.5) side += s.normalized();
      }
      if (compensate &&
          !(std::abs(side.normalized().dot(plane.normal)) >= kMinSideCosine && side.norm() > 0)) {
        return SideUnknown("was above or below the plane");
      }
      if (!side.isZero() && side.dot(f.direction) < 0) f.direction = -f.direction;
      for (const Eigen::Vector3d& p : points)
        f.residuals_mm.push_back(f.direction.dot(p - plane.centroid));
      f.compensation_mm = -o.tip_radius_mm;
      f.point += f.compensation_mm * f.direction;
      break;
    }
    case FeatureKind::kSphere: {
      if (!(plane.singular_values[2] > flat))
        return Status::Degenerate("the points are (nearly) coplanar: no unique sphere");
      // Algebraic start, centred for conditioning.
      Eigen::MatrixXd A(n, 4);
      Eigen::VectorXd b(n);
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d d = points[i] - plane.centroid;
        A.row(i) << 2 * d.x(), 2 * d.y(), 2 * d.z(), 1;
        b[i] = d.squaredNorm();
      }
      const Eigen::Vector4d s = A.colPivHouseholderQr().solve(b);
      double c[3], r[1];
      Eigen::Vector3d::Map(c) = plane.centroid + s.head<3>();
      r[0] = std::sqrt(std::max(0.0, s[3] + s.head<3>().squaredNorm()));
      ceres::Problem problem;
      for (const Eigen::Vector3d& p : points) {
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<SphereResidual, 1, 3, 1>(new SphereResidual(p)),
            nullptr, c, r);
      }
      Solve(&problem, o.max_iterations);
      f.point = Eigen::Map<Eigen::Vector3d>(c);
      f.centres_radius_mm = r[0];
      std::vector<Eigen::Vector3d> radial;
      for (const Eigen::Vector3d& p : points) {
        radial.push_back((p - f.point).normalized());
        f.residuals_mm.push_back((p - f.point).norm() - r[0]);
      }
      if (compensate) {
        std::optional<bool> outside = o.side == StylusSide::kAuto
                                          ? OutsideFromShafts(radial, shafts)
                                          : std::optional<bool>(o.side == StylusSide::kOutside);
        if (!outside) return SideUnknown("touched the sphere from outside or inside");
        f.stylus_outside = *outside;
      } else {
        f.stylus_outside = o.side != StylusSide::kInside;
      }
      break;
    }
    case FeatureKind::kCircle:
    case FeatureKind::kCylinder: {
      Eigen::Vector3d axis = plane.normal;
      if (kind == FeatureKind::kCylinder) {
        double best = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector3d& a : HemisphereDirections(o.cylinder_directions)) {
          Eigen::Vector3d u, v;
          Basis(a, &u, &v);
          std::vector<Eigen::Vector2d> q;
          for (const Eigen::Vector3d& p : points) q.emplace_back(u.dot(p), v.dot(p));
          Eigen::Vector2d c2;
          double r2 = 0, cost = 0;
          if (KasaCircle(q, &c2, &r2, &cost) && cost < best) {
            best = cost;
            axis = a;
          }
        }
        if (!std::isfinite(best)) return Status::Degenerate("no cylinder fits the points");
      }
      Eigen::Vector3d u, v;
      Basis(axis, &u, &v);
      std::vector<Eigen::Vector2d> q;
      for (const Eigen::Vector3d& p : points)
        q.emplace_back(u.dot(p - plane.centroid), v.dot(p - plane.centroid));
      Eigen::Vector2d c2;
      double r0 = 0;
      if (!KasaCircle(q, &c2, &r0, nullptr))
        return Status::Degenerate(std::string("no ") + FeatureKindName(kind) + " fits the points");
      double c[3], a[3], r[1] = {r0};
      Eigen::Vector3d::Map(c) = plane.centroid + c2.x() * u + c2.y() * v;
      Eigen::Vector3d::Map(a) = axis;
      ceres::Problem problem;
      for (const Eigen::Vector3d& p : points) {
        if (kind == FeatureKind::kCylinder) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CylinderResidual, 1, 3, 3, 1>(
                                       new CylinderResidual(p)),
                                   nullptr, c, a, r);
        } else {
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<CircleResidual, 2, 3, 3, 1>(new CircleResidual(p)),
              nullptr, c, a, r);
        }
      }
      problem.SetManifold(a, new ceres::SphereManifold<3>());
      Solve(&problem, o.max_iterations);
      const Eigen::Vector3d ax = Eigen::Map<Eigen::Vector3d>(a).normalized();
      Eigen::Vector3d cc = Eigen::Map<Eigen::Vector3d>(c);
      // The cylinder's centre slides along its axis freely: put it by the points.
      if (kind == FeatureKind::kCylinder) cc += ax.dot(plane.centroid - cc) * ax;
      f.point = cc;
      f.direction = ax;
      f.centres_radius_mm = r[0];
      std::vector<Eigen::Vector3d> radial;
      for (const Eigen::Vector3d& p : points) {
        const Eigen::Vector3d d = p - cc;
        const double h = ax.dot(d);
        const Eigen::Vector3d e = d - h * ax;
        radial.push_back(e.normalized());
        const double rho = e.norm() - r[0];
        // A circle's residual is the distance from the circle line in 3-D.
        f.residuals_mm.push_back(
            kind == FeatureKind::kCylinder ? rho : std::copysign(std::hypot(rho, h), rho));
      }
      if (compensate) {
        std::optional<bool> outside = o.side == StylusSide::kAuto
                                          ? OutsideFromShafts(radial, shafts)
                                          : std::optional<bool>(o.side == StylusSide::kOutside);
        if (!outside)
          return SideUnknown(kind == FeatureKind::kCylinder
                                 ? "touched a shaft or a bore"
                                 : "touched the circle from outside or inside");
        f.stylus_outside = *outside;
      } else {
        f.stylus_outside = o.side != StylusSide::kInside;
      }
      break;
    }
  }
  if (kind != FeatureKind::kPlane) {
    f.compensation_mm = f.stylus_outside ? -o.tip_radius_mm : o.tip_radius_mm;
    f.radius_mm = f.centres_radius_mm + f.compensation_mm;
    if (!(f.radius_mm > 0))
      return Status::Degenerate("the tip radius is larger than the fitted radius");
  }
  double ss = 0, lo = 0, hi = 0;
  for (double r : f.residuals_mm) {
    ss += r * r;
    f.max_mm = std::max(f.max_mm, std::abs(r));
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  f.rms_mm = std::sqrt(ss / n);
  f.form_mm = hi - lo;
  return f;
}

namespace {

enum class Element { kPoint, kLine, kPlane };

Element ElementOf(const Feature& f) {
  switch (f.kind) {
    case FeatureKind::kPlane:
      return Element::kPlane;
    case FeatureKind::kCylinder:
      return Element::kLine;
    default:
      return Element::kPoint;
  }
}

double AcuteAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) / kDeg;
}

double PointLineDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& c,
                         const Eigen::Vector3d& a) {
  const Eigen::Vector3d d = p - c;
  return (d - d.dot(a) * a).norm();
}

constexpr double kParallelDeg = 1.0;

}  // namespace

FeatureRelation RelateFeatures(const Feature& a, const Feature& b) {
  FeatureRelation r;
  Element ea = ElementOf(a), eb = ElementOf(b);
  const Feature* fa = &a;
  const Feature* fb = &b;
  // Order the pair point < line < plane so each case is written once.
  if (static_cast<int>(ea) > static_cast<int>(eb)) {
    std::swap(ea, eb);
    std::swap(fa, fb);
  }
  const bool a_has_dir = fa->kind != FeatureKind::kSphere;
  const bool b_has_dir = fb->kind != FeatureKind::kSphere;
  if (a_has_dir && b_has_dir) r.angle_deg = AcuteAngleDeg(fa->direction, fb->direction);
  if (ea == Element::kPoint && eb == Element::kPoint) {
    r.what = "point-point";
    r.distance_mm = (fa->point - fb->point).norm();
  } else if (ea == Element::kPoint && eb == Element::kLine) {
    r.what = "point-line";
    r.distance_mm = PointLineDistance(fa->point, fb->point, fb->direction);
  } else if (ea == Element::kPoint && eb == Element::kPlane) {
    r.what = "point-plane";
    r.distance_mm = fb->direction.dot(fa->point - fb->point);
  } else if (ea == Element::kLine && eb == Element::kLine) {
    r.what = "line-line";
    const Eigen::Vector3d w = fa->direction.cross(fb->direction);
    if (*r.angle_deg < kParallelDeg || w.norm() < 1e-12) {
      r.distance_mm = PointLineDistance(fb->point, fa->point, fa->direction);
    } else {
      r.distance_mm = std::abs(w.normalized().dot(fb->point - fa->point));
    }
  } else if (ea == Element::kLine && eb == Element::kPlane) {
    r.what = "line-plane";
    r.angle_deg = 90 - *r.angle_deg;  // the line's angle to the plane
    if (*r.angle_deg < kParallelDeg) r.distance_mm = fb->direction.dot(fa->point - fb->point);
  } else {
    r.what = "plane-plane";
    if (*r.angle_deg < kParallelDeg) {
      // Each plane's point from the other, averaged: symmetric in the two planes.
      r.distance_mm = 0.5 * (std::abs(fa->direction.dot(fb->point - fa->point)) +
                             std::abs(fb->direction.dot(fa->point - fb->point)));
    }
  }
  return r;
}

}  // namespace ocelli
