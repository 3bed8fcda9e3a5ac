#include "ocelli/detect/synthetic.h"

#include <cmath>
#include <random>

#include "ocelli/util/check.h"

namespace ocelli {

Camera SyntheticCamera(const SyntheticFramesOptions& o) {
  Camera cam;
  cam.camera_id = CameraId(0);
  cam.width = o.width;
  cam.height = o.height;
  const double cx = 0.5 * (o.width - 1) + 2.5, cy = 0.5 * (o.height - 1) - 1.5;
  if (o.distortion) {
    cam.model_id = CameraModelId::kOpenCV;
    cam.params = {o.focal_px, o.focal_px * 0.998, cx, cy, -0.12, 0.08, 0.0004, -0.0003, 0.0};
  } else {
    cam.model_id = CameraModelId::kPinhole;
    cam.params = {o.focal_px, o.focal_px, cx, cy};
  }
  return cam;  // identity pose: world = camera frame
}

SyntheticFrame RenderSyntheticFrame(const Camera& camera,
                                    const std::vector<Eigen::Vector3d>& centers, double radius_mm,
                                    const RenderOptions& render, std::mt19937_64* rng) {
  SyntheticFrame f;
  std::vector<SphereInstance> inst;
  for (size_t i = 0; i < centers.size(); ++i) {
    SphereInstance s;
    s.marker = MarkerId(static_cast<int64_t>(i));
    s.center_in_world = camera.cam_from_world.Inverse() * centers[i];
    s.radius_mm = radius_mm;
    inst.push_back(s);
    SyntheticSphere t;
    t.center_in_cam = centers[i];
    t.projected_center_px = camera.ImgFromCam(centers[i]);
    const auto sil = ProjectSphereSilhouette(camera, centers[i], radius_mm);
    OCELLI_CHECK_MSG(sil.has_value(), "sphere not in front of the camera");
    t.silhouette = *sil;
    f.spheres.push_back(t);
  }
  f.image = RenderSpheres(camera, inst, render, rng);
  return f;
}

std::vector<SyntheticFrame> RenderSyntheticFrames(const Camera& camera,
                                                  const SyntheticFramesOptions& o, int n) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  RenderOptions render = o.render;
  render.noise_sigma = o.noise_sigma;
  const double f = camera.CalibrationMatrix()(0, 0);
  std::vector<SyntheticFrame> frames;
  frames.reserve(n);
  for (int i = 0; i < n; ++i) {
    std::vector<Eigen::Vector3d> centers;
    std::vector<std::pair<Eigen::Vector2d, double>> placed;
    for (int s = 0; s < o.spheres_per_frame; ++s) {
      for (int attempt = 0; attempt < 200; ++attempt) {
        const double r_px = o.min_radius_px + (o.max_radius_px - o.min_radius_px) * uni(rng);
        const double margin = r_px + o.border_gap_px + 2;
        const Eigen::Vector2d uv(margin + (o.width - 1 - 2 * margin) * uni(rng),
                                 margin + (o.height - 1 - 2 * margin) * uni(rng));
        const Eigen::Vector2d xy = camera.CamFromImg(uv);
        const Eigen::Vector3d ray = Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
        const double dist = o.sphere_radius_mm * f / r_px;
        const Eigen::Vector3d c = dist * ray;
        const auto sil = ProjectSphereSilhouette(camera, c, o.sphere_radius_mm);
        if (!sil) continue;
        const Eigen::Vector2d& m = sil->centroid_px;
        const double r = sil->radius_px * 1.1;  // ellipse: allow for the major axis
        const double g = o.border_gap_px + r;
        if (m.x() < g - 0.5 || m.y() < g - 0.5 || m.x() > o.width - 0.5 - g ||
            m.y() > o.height - 0.5 - g) {
          continue;
        }
        bool clash = false;
        for (const auto& [pm, pr] : placed) {
          if ((pm - m).norm() < pr + r + o.min_gap_px) clash = true;
        }
        if (clash) continue;
        placed.push_back({m, r});
        centers.push_back(c);
        break;
      }
    }
    frames.push_back(RenderSyntheticFrame(camera, centers, o.sphere_radius_mm, render, &rng));
  }
  return frames;
}

}  // namespace ocelli
