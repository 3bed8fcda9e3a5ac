#include "ocelli/bench/bodies_benchmark.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "ocelli/bodies/body_tracker.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

using Clock = std::chrono::steady_clock;

struct Scene {
  std::vector<BodyDefinition> defs;
  struct Set {
    std::vector<Marker3d> markers;
    FrameSet frame_set;
    std::vector<Rigid3d> truth;
  };
  std::vector<Set> sets;
};

// Random designs in a 160 mm box until the set passes the design checks.
std::vector<BodyDefinition> MakeDesigns(int n, int m, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(-80, 80);
  std::vector<BodyDefinition> defs;
  while (static_cast<int>(defs.size()) < n) {
    BodyDefinition d;
    d.name = "body" + std::to_string(defs.size());
    for (int k = 0; k < m; ++k)
      d.markers_mm.push_back(DrawVector3(u, *rng).cwiseProduct(Eigen::Vector3d(1, 1, 0.4)));
    std::vector<BodyDefinition> trial = defs;
    trial.push_back(d);
    if (CheckBodySet(trial).empty()) defs.push_back(d);
  }
  return defs;
}

Scene MakeScene(const BodiesBenchOptions& o, const Rig& rig) {
  std::mt19937_64 rng(o.seed);
  Scene s;
  s.defs = MakeDesigns(o.bodies, o.markers_per_body, &rng);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(-1, 1);
  // Bodies on a ring of 250 mm radius, loose markers anywhere in a 600 mm box.
  std::vector<Eigen::Vector3d> loose;
  for (int i = 0; i < o.loose_markers; ++i)
    loose.push_back(DrawVector3(u, rng).cwiseProduct(Eigen::Vector3d(300, 300, 150)));
  for (int f = 0; f < o.frame_sets; ++f) {
    Scene::Set set;
    int64_t id = 0;
    std::vector<Eigen::Vector3d> truth_points;
    for (int b = 0; b < o.bodies; ++b) {
      const double a = 2 * M_PI * b / o.bodies + 0.01 * f;
      const Rigid3d pose(
          Eigen::Quaterniond(
              Eigen::AngleAxisd(0.3 * b + 0.02 * f, Eigen::Vector3d(b, 1, 2).normalized())),
          Eigen::Vector3d(250 * std::cos(a), 250 * std::sin(a), 40 * std::sin(0.1 * f + b)));
      set.truth.push_back(pose);
      for (const Eigen::Vector3d& x : s.defs[b].markers_mm) truth_points.push_back(pose * x);
    }
    for (const Eigen::Vector3d& p : loose)
      truth_points.push_back(p + Eigen::Vector3d(0, 0, 0.5 * f));
    for (const Eigen::Vector3d& p : truth_points) {
      Marker3d m;
      m.id = MarkerId(id++);
      m.p_in_world = p + 0.05 * DrawVector3(n01, rng);
      m.covariance = 0.0025 * Eigen::Matrix3d::Identity();
      m.n_cameras = 4;
      set.markers.push_back(m);
    }
    for (const Camera& cam : rig.cameras) {
      CameraObservations co;
      co.camera_id = cam.camera_id;
      for (size_t i = 0; i < truth_points.size(); ++i) {
        const auto uv = cam.ImgFromWorld(truth_points[i]);
        if (!uv) continue;
        Observation2d obs;
        obs.uv_px = *uv + 0.1 * DrawVector2(n01, rng);
        obs.marker_id = set.markers[i].id;
        co.observations.push_back(obs);
      }
      set.frame_set.cameras.push_back(co);
    }
    s.sets.push_back(std::move(set));
  }
  return s;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace

BodiesBenchResult RunBodiesBench(const BodiesBenchOptions& o) {
  OCELLI_CHECK(o.bodies >= 1 && o.markers_per_body >= 3 && o.frame_sets >= 1);
  const Rig rig = PaperRig();
  // Not const: with rename_markers off the trackers read the sets' markers in place.
  Scene scene = MakeScene(o, rig);
  BodiesBenchResult result;
  const int64_t budget_ns = static_cast<int64_t>(o.seconds_per_row * 1e9);

  auto time_rows = [&](const std::string& method, auto&& one) {
    BodiesBenchRow row;
    row.method = method;
    std::vector<double> us;
    int64_t found = 0, total = 0;
    double se = 0;
    const Clock::time_point start = Clock::now();
    for (int64_t k = 0;; ++k) {
      Scene::Set& set = scene.sets[k % scene.sets.size()];
      const Clock::time_point t0 = Clock::now();
      const std::vector<BodyPose>* poses = one(set, k);
      const Clock::time_point t1 = Clock::now();
      if (k >= 2) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (poses) {
        for (const BodyPose& p : *poses) {
          if (p.predicted) continue;
          const int b = std::stoi(p.name.substr(4));
          se += (p.world_from_body_translation - set.truth[b].translation).squaredNorm();
          ++found;
        }
        total += o.bodies;
      }
      if (t1 - start > std::chrono::nanoseconds(budget_ns) && us.size() >= 8) break;
    }
    double sum = 0;
    for (double v : us) sum += v;
    row.frame_sets = static_cast<int64_t>(us.size());
    row.mean_us = us.empty() ? 0 : sum / us.size();
    row.p50_us = Percentile(us, 0.5);
    row.p99_us = Percentile(us, 0.99);
    row.found_fraction = total ? static_cast<double>(found) / total : 0;
    row.position_rmse_mm = found ? std::sqrt(se / found) : 0;
    result.rows.push_back(row);
  };

  BodyTrackerOptions opt;
  opt.rename_markers = false;  // the scene's markers are reused, unchanged
  opt.sigma_px = 0.1;
  {
    BodyTracker tracker(rig, scene.defs, opt);
    time_rows("tracked", [&](Scene::Set& set, int64_t k) {
      return &tracker.Process(set.frame_set, k * 0.01, &set.markers);
    });
  }
  {
    BodyTrackerOptions o3 = opt;
    o3.refine_2d = false;
    BodyTracker tracker(rig, scene.defs, o3);
    time_rows("tracked_3d", [&](Scene::Set& set, int64_t k) {
      return &tracker.Process(set.frame_set, k * 0.01, &set.markers);
    });
  }
  {
    BodyTracker tracker(rig, scene.defs, opt);
    time_rows("search", [&](Scene::Set& set, int64_t k) {
      tracker.Reset();  // no prior
      return &tracker.Process(set.frame_set, k * 0.01, &set.markers);
    });
  }
  {
    std::vector<BodyPose> poses(o.bodies);
    time_rows("kabsch_only", [&](Scene::Set& set, int64_t) {
      int first = 0;
      for (int b = 0; b < o.bodies; ++b) {
        const int m = static_cast<int>(scene.defs[b].markers_mm.size());
        Eigen::Matrix3Xd src(3, m), dst(3, m);
        for (int i = 0; i < m; ++i) {
          src.col(i) = scene.defs[b].markers_mm[i];
          dst.col(i) = set.markers[first + i].p_in_world;
        }
        first += m;
        const Eigen::Matrix4d T = Eigen::umeyama(src, dst, false);
        poses[b].name = scene.defs[b].name;
        poses[b].world_from_body_translation = T.topRightCorner<3, 1>();
        poses[b].world_from_body_rotation =
            Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
      }
      return &poses;
    });
  }
  return result;
}

}  // namespace ocelli
