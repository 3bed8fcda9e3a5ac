#include "ocelli/camera/sphere_image.h"

#include <ceres/jet.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include "ocelli/util/check.h"

namespace ocelli {

namespace {

using Jet1 = ceres::Jet<double, 1>;

// Orthonormal e1, e2 perpendicular to the unit vector a.
void Basis(const Eigen::Vector3d& a, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper =
      std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *e1 = a.cross(helper).normalized();
  *e2 = a.cross(*e1);
}

// Silhouette (area centroid, equivalent radius) of the cone of half-angle alpha around
// the unit axis a. False if part of the cone points behind the camera.
bool ConeSilhouette(const Camera& cam, const std::vector<Jet1>& params, const Eigen::Vector3d& a,
                    double alpha, int n, SphereSilhouette* out) {
  if (!(alpha > 0) || alpha >= std::numbers::pi / 2) return false;
  // Every boundary ray in front: the angle between a and +z plus alpha below 90 deg,
  // with some margin so the model is evaluated where it is meant to be.
  const double axis_angle = std::acos(std::clamp(a.z(), -1.0, 1.0));
  if (axis_angle + alpha > 0.47 * std::numbers::pi) return false;
  Eigen::Vector3d e1, e2;
  Basis(a, &e1, &e2);
  const Eigen::Vector2d u0 = cam.ImgFromCam(a);
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  double area = 0, mu = 0, mv = 0;
  for (int k = 0; k < n; ++k) {
    const double t = 2 * std::numbers::pi * k / n;
    const double ct = std::cos(t), st = std::sin(t);
    const Eigen::Vector3d d = ca * a + sa * (ct * e1 + st * e2);
    const Eigen::Vector3d dd = sa * (-st * e1 + ct * e2);
    Jet1 x(d.x(), 0), y(d.y(), 0), z(d.z(), 0);
    x.v[0] = dd.x();
    y.v[0] = dd.y();
    z.v[0] = dd.z();
    Jet1 u, v;
    CameraModelImgFromCam(cam.model_id, params.data(), x, y, z, &u, &v);
    // Relative to the axis image, so the integrals do not cancel large numbers.
    const double pu = u.a - u0.x(), pv = v.a - u0.y();
    const double du = u.v[0], dv = v.v[0];
    area += pu * dv;
    mu += 0.5 * pu * pu * dv;
    mv -= 0.5 * pv * pv * du;
  }
  const double dt = 2 * std::numbers::pi / n;
  area *= dt;
  mu *= dt;
  mv *= dt;
  if (!(std::abs(area) > 0)) return false;
  out->centroid_px = u0 + Eigen::Vector2d(mu / area, mv / area);
  out->radius_px = std::sqrt(std::abs(area) / std::numbers::pi);
  return out->centroid_px.allFinite();
}

Eigen::Vector3d AxisFromPixel(const Camera& cam, const Eigen::Vector2d& uv) {
  const Eigen::Vector2d xy = cam.CamFromImg(uv);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

}  // namespace

void SphereCenterOptions::Check() const {
  OCELLI_CHECK_MSG(boundary_samples >= 8, "boundary_samples " << boundary_samples);
  OCELLI_CHECK_MSG(max_iterations >= 1, "max_iterations " << max_iterations);
  OCELLI_CHECK_MSG(tolerance_px > 0, "tolerance_px " << tolerance_px);
}

std::optional<SphereSilhouette> ProjectSphereSilhouette(const Camera& camera,
                                                        const Eigen::Vector3d& center_in_cam,
                                                        double radius_mm,
                                                        const SphereCenterOptions& options) {
  options.Check();
  const double dist = center_in_cam.norm();
  if (!(dist > radius_mm) || radius_mm <= 0) return std::nullopt;
  const std::vector<Jet1> params(camera.params.begin(), camera.params.end());
  SphereSilhouette s;
  if (!ConeSilhouette(camera, params, center_in_cam / dist, std::asin(radius_mm / dist),
                      options.boundary_samples, &s)) {
    return std::nullopt;
  }
  return s;
}

Result<SphereCenterResult> CorrectSphereCenter(const Camera& camera, double sphere_radius_mm,
                                               const Eigen::Vector2d& centroid_px, double radius_px,
                                               const SphereCenterOptions& options) {
  options.Check();
  OCELLI_CHECK_MSG(sphere_radius_mm > 0, "sphere_radius_mm " << sphere_radius_mm);
  if (!(radius_px > 0) || !centroid_px.allFinite()) {
    return Status::InvalidArgument("sphere centre: radius must be > 0 and the centre finite");
  }
  const std::vector<Jet1> params(camera.params.begin(), camera.params.end());
  const int n = options.boundary_samples;
  auto model = [&](const Eigen::Vector3d& x, Eigen::Vector3d* f) {
    SphereSilhouette s;
    if (!ConeSilhouette(camera, params, AxisFromPixel(camera, x.head<2>()), x(2), n, &s)) {
      return false;
    }
    *f = Eigen::Vector3d(s.centroid_px.x() - centroid_px.x(), s.centroid_px.y() - centroid_px.y(),
                         s.radius_px - radius_px);
    return true;
  };
  SphereCenterResult out;
  // The chord method first: the silhouette's centroid moves with the axis one for one
  // (the correction changes by ~1e-4 px per px of image), and its radius grows in
  // proportion to the half-angle, so "move the axis by the centroid's error, scale the
  // half-angle by the radius' ratio" contracts by ~1e-4 per step: 2-3 evaluations of the
  // model reach the tolerance where Newton with a numeric Jacobian needs ~7 per step.
  // Newton below is the fallback (extreme lenses, large blobs).
  if (options.chord_first) {
    // The half-angle to start from: a cone of small half-angle alpha whose axis is theta
    // off the optical axis images (pinhole, focal length f) with an area-equivalent
    // radius of f alpha / cos^1.5(theta).
    const double fx = camera.CalibrationMatrix()(0, 0);
    const double cos_theta = AxisFromPixel(camera, centroid_px).z();
    Eigen::Vector3d y(centroid_px.x(), centroid_px.y(),
                      std::min(radius_px / std::max(fx, 1.0) * std::pow(cos_theta, 1.5), 1.0));
    for (int it = 0; it < 8; ++it) {
      SphereSilhouette s;
      if (!ConeSilhouette(camera, params, AxisFromPixel(camera, y.head<2>()), y(2), n, &s) ||
          !(s.radius_px > 0)) {
        break;
      }
      const Eigen::Vector2d step = centroid_px - s.centroid_px;
      const double next_alpha = y(2) * radius_px / s.radius_px;
      const bool converged =
          step.norm() < options.tolerance_px && std::abs(next_alpha - y(2)) < 1e-9 * y(2);
      y.head<2>() += step;
      y(2) = next_alpha;
      if (!(y(2) > 0) || y(2) >= 1.5 || !y.allFinite()) break;
      if (converged) {
        out.uv_px = y.head<2>();
        out.half_angle_rad = y(2);
        out.distance_mm = sphere_radius_mm / std::sin(y(2));
        out.iterations = it + 1;
        return out;
      }
    }
  }
  // Start: the axis through the measured centroid, the half-angle scaled from a probe.
  Eigen::Vector3d x(centroid_px.x(), centroid_px.y(), 0.01);
  {
    SphereSilhouette probe;
    if (!ConeSilhouette(camera, params, AxisFromPixel(camera, centroid_px), 0.01, n, &probe)) {
      return Status::Degenerate("sphere centre: the silhouette is not in front of the camera");
    }
    x(2) = std::min(0.01 * radius_px / probe.radius_px, 1.0);
  }
  for (int it = 0; it < options.max_iterations; ++it) {
    Eigen::Vector3d f;
    if (!model(x, &f)) return Status::Degenerate("sphere centre: model left the camera's view");
    Eigen::Matrix3d jac;
    const double h[3] = {1e-3, 1e-3, 1e-6 * std::max(x(2), 1e-3)};
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d xp = x, xm = x, fp, fm;
      xp(k) += h[k];
      xm(k) -= h[k];
      if (!model(xp, &fp) || !model(xm, &fm)) {
        return Status::Degenerate("sphere centre: model left the camera's view");
      }
      jac.col(k) = (fp - fm) / (2 * h[k]);
    }
    const Eigen::Vector3d step = jac.partialPivLu().solve(-f);
    if (!step.allFinite()) return Status::Degenerate("sphere centre: singular Jacobian");
    x += step;
    if (x(2) <= 0) x(2) = 1e-4;
    out.iterations = it + 1;
    if (step.head<2>().norm() < options.tolerance_px && std::abs(step(2)) < 1e-9 * x(2)) break;
    if (it + 1 == options.max_iterations) {
      return Status::Degenerate("sphere centre: Newton did not converge");
    }
  }
  out.uv_px = x.head<2>();
  out.newton = true;
  out.half_angle_rad = x(2);
  out.distance_mm = sphere_radius_mm / std::sin(x(2));
  return out;
}

SphereCenterTable::SphereCenterTable(const Camera& camera, const SphereCenterOptions& options)
    : camera_(camera), options_(options) {
  options_.Check();
  nx_ = static_cast<int>(std::ceil(std::max(camera.width - 1, 1) / kCellPx)) + 1;
  ny_ = static_cast<int>(std::ceil(std::max(camera.height - 1, 1) / kCellPx)) + 1;
  nodes_.resize(static_cast<size_t>(nx_) * ny_);
}

const SphereCenterTable::Node& SphereCenterTable::NodeAt(int i, int j) {
  Node& n = nodes_[static_cast<size_t>(j) * nx_ + i];
  if (n.state != 0) return n;
  ++nodes_solved_;
  // Two radii spanning the range blobs come in; the r^4 term carries what the r^2 one
  // misses for large blobs.
  constexpr double r1 = 8, r2 = 24;
  const Eigen::Vector2d at(i * kCellPx, j * kCellPx);
  const Result<SphereCenterResult> s1 = CorrectSphereCenter(camera_, 1.0, at, r1, options_);
  const Result<SphereCenterResult> s2 = CorrectSphereCenter(camera_, 1.0, at, r2, options_);
  if (!s1.ok() || !s2.ok()) {
    n.state = -1;
    return n;
  }
  const Eigen::Vector2d q1 = (s1->uv_px - at) / (r1 * r1), q2 = (s2->uv_px - at) / (r2 * r2);
  n.b = (q2 - q1) / (r2 * r2 - r1 * r1);
  n.a = q1 - n.b * (r1 * r1);
  n.state = 1;
  return n;
}

Result<Eigen::Vector2d> SphereCenterTable::Correct(const Eigen::Vector2d& centroid_px,
                                                   double radius_px) {
  if (!(radius_px > 0) || !centroid_px.allFinite()) {
    return Status::InvalidArgument("sphere centre: radius must be > 0 and the centre finite");
  }
  const double gu = centroid_px.x() / kCellPx, gv = centroid_px.y() / kCellPx;
  const int i = static_cast<int>(std::floor(gu)), j = static_cast<int>(std::floor(gv));
  auto exact = [&]() -> Result<Eigen::Vector2d> {
    Result<SphereCenterResult> r =
        CorrectSphereCenter(camera_, 1.0, centroid_px, radius_px, options_);
    if (!r.ok()) return r.status();
    return r->uv_px;
  };
  if (radius_px > kMaxRadiusPx || i < 0 || j < 0 || i + 1 >= nx_ || j + 1 >= ny_) return exact();
  const Node& n00 = NodeAt(i, j);
  const Node& n10 = NodeAt(i + 1, j);
  const Node& n01 = NodeAt(i, j + 1);
  const Node& n11 = NodeAt(i + 1, j + 1);
  if (n00.state < 0 || n10.state < 0 || n01.state < 0 || n11.state < 0) return exact();
  const double fu = gu - i, fv = gv - j;
  const double w00 = (1 - fu) * (1 - fv), w10 = fu * (1 - fv), w01 = (1 - fu) * fv, w11 = fu * fv;
  const Eigen::Vector2d a = w00 * n00.a + w10 * n10.a + w01 * n01.a + w11 * n11.a;
  const Eigen::Vector2d b = w00 * n00.b + w10 * n10.b + w01 * n01.b + w11 * n11.b;
  const double r2 = radius_px * radius_px;
  return Eigen::Vector2d(centroid_px + r2 * (a + r2 * b));
}

}  // namespace ocelli
