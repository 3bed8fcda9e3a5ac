#include "ocelli/sim/synthetic.h"

#include <algorithm>
#include <cmath>

#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

Camera MakeCamera(int id, CameraModelId model, const SyntheticRigOptions& o, double k1,
                  const Rigid3d& cam_from_world) {
  Camera c;
  c.camera_id = CameraId(id);
  c.model_id = model;
  c.width = o.width;
  c.height = o.height;
  const double cx = 0.5 * (o.width - 1), cy = 0.5 * (o.height - 1);
  switch (model) {
    case CameraModelId::kPinhole:
      c.params = {o.focal_px, o.focal_px, cx, cy};
      break;
    case CameraModelId::kOpenCV:
      c.params = {o.focal_px, o.focal_px, cx, cy, k1, 0.0, 0.0, 0.0, 0.0};
      break;
    case CameraModelId::kZhangInverse:
    case CameraModelId::kZhang:
      c.params = {o.focal_px, o.focal_px, 0.0, cx, cy, k1, 0.0};
      break;
    default:
      OCELLI_CHECK_MSG(false, "synthetic rigs use pinhole, opencv or zhang models");
  }
  c.cam_from_world = cam_from_world;
  return c;
}

}  // namespace

Rig MakeRingRig(const SyntheticRigOptions& o) {
  OCELLI_CHECK_GE(o.num_cameras, 1);
  Rig rig;
  for (int i = 0; i < o.num_cameras; ++i) {
    const double a = 2 * M_PI * i / o.num_cameras;
    const double h = (i % 2 == 0 ? 1.0 : -0.6) * o.height_mm;
    const double r = std::sqrt(std::max(o.distance_mm * o.distance_mm - h * h, 1.0));
    const Eigen::Vector3d eye(r * std::cos(a), r * std::sin(a), h);
    const Rigid3d pose = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(
        MakeCamera(i, o.k1 != 0 ? CameraModelId::kOpenCV : CameraModelId::kPinhole, o, o.k1, pose));
  }
  return rig;
}

Rig MakeRandomRig(int num_cameras, const SyntheticRigOptions& o, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Rig rig;
  for (int i = 0; i < num_cameras; ++i) {
    const double azimuth = 2 * M_PI * u01(*rng);
    const double elevation = (-30.0 + 90.0 * u01(*rng)) * M_PI / 180.0;
    const double dist = o.distance_mm * (0.8 + 0.7 * u01(*rng));
    const Eigen::Vector3d eye =
        dist * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                               std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    std::uniform_real_distribution<double> u100(-100.0, 100.0);
    const Eigen::Vector3d target = DrawVector3(u100, *rng);
    const double roll = 2 * M_PI * u01(*rng);
    const Eigen::Vector3d up(std::cos(roll), std::sin(roll), 1.0);
    const Rigid3d pose = LookAt(eye, target, up);
    const int kind = static_cast<int>(3 * u01(*rng));
    if (kind == 0) {
      rig.cameras.push_back(MakeCamera(i, CameraModelId::kPinhole, o, 0.0, pose));
    } else if (kind == 1) {
      rig.cameras.push_back(MakeCamera(i, CameraModelId::kOpenCV, o, -0.3 + 0.4 * u01(*rng), pose));
    } else {
      rig.cameras.push_back(MakeCamera(i, CameraModelId::kZhangInverse, o, 0.2 * u01(*rng), pose));
    }
  }
  return rig;
}

FrameSet MakeSyntheticFrameSet(const Rig& rig, std::span<const Eigen::Vector3d> points,
                               std::span<const int64_t> track_ids, int64_t sequence, double time_s,
                               const SyntheticObservationOptions& options, std::mt19937_64* rng,
                               const std::vector<std::vector<int>>& hidden) {
  OCELLI_CHECK_EQ(points.size(), track_ids.size());
  OCELLI_CHECK(hidden.empty() || hidden.size() == points.size());
  std::normal_distribution<double> noise(0.0, options.noise_px);
  FrameSet fs;
  fs.sequence = sequence;
  fs.time_s = time_s;
  for (int c = 0; c < static_cast<int>(rig.cameras.size()); ++c) {
    const Camera& cam = rig.cameras[c];
    CameraObservations co;
    co.camera_id = cam.camera_id;
    co.sequence = sequence;
    co.timestamp_ns = static_cast<int64_t>(std::llround(time_s * 1e9));
    for (size_t k = 0; k < points.size(); ++k) {
      if (!hidden.empty() && std::find(hidden[k].begin(), hidden[k].end(), c) != hidden[k].end()) {
        continue;
      }
      const auto uv = cam.ImgFromWorld(points[k]);
      if (!uv) continue;
      Observation2d o;
      o.uv_px = *uv + DrawVector2(noise, *rng);
      if (options.clip_to_image && !cam.InImage(o.uv_px)) continue;
      o.radius_px = 5.0;
      o.score = 1.0;
      o.track_id = Track2dId(track_ids[k]);
      co.observations.push_back(o);
    }
    std::uniform_real_distribution<double> uu(0.0, cam.width - 1.0), uv(0.0, cam.height - 1.0);
    for (int k = 0; k < options.clutter_per_camera; ++k) {
      Observation2d o;
      // One draw a statement: see random_draws.h.
      const double cu = uu(*rng);
      const double cv = uv(*rng);
      o.uv_px = Eigen::Vector2d(cu, cv);
      o.radius_px = 5.0;
      o.score = 0.5;
      o.track_id = Track2dId(1000000000 +
                             (sequence * rig.cameras.size() + c) * options.clutter_per_camera + k);
      co.observations.push_back(o);
    }
    if (options.shuffle) std::shuffle(co.observations.begin(), co.observations.end(), *rng);
    fs.cameras.push_back(std::move(co));
  }
  return fs;
}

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
        const Eigen::Vector2d s = DrawVector2(uni, rng);
        const Eigen::Vector2d uv(margin + (o.width - 1 - 2 * margin) * s.x(),
                                 margin + (o.height - 1 - 2 * margin) * s.y());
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
