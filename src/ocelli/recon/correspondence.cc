#include "ocelli/recon/correspondence.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "ocelli/geometry/triangulation.h"
#include "ocelli/util/check.h"

namespace ocelli {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

std::string CorrespondenceOptions::Validate() const {
  std::ostringstream os;
  if (!(c_mm > 0))
    os << "c_mm must be > 0 (got " << c_mm << ")";
  else if (!(d_max_mm > 0))
    os << "d_max_mm must be > 0 (got " << d_max_mm << ")";
  else if (max_goals < 1)
    os << "max_goals must be >= 1 (got " << max_goals << ")";
  else if (!(goal_distance_threshold_mm > 0))
    os << "goal_distance_threshold_mm must be > 0 (got " << goal_distance_threshold_mm << ")";
  else if (n_min_cameras < 1)
    os << "n_min_cameras must be >= 1 (got " << n_min_cameras << ")";
  else if (n_min_cameras_new < 1)
    os << "n_min_cameras_new must be >= 1 (got " << n_min_cameras_new << ")";
  else if (!(anchor_distance_mm >= 0))
    os << "anchor_distance_mm must be >= 0 (got " << anchor_distance_mm << ")";
  else if (!(adopt_distance_mm >= 0))
    os << "adopt_distance_mm must be >= 0 (got " << adopt_distance_mm << ")";
  else if (!(min_ray_sin_angle >= 0 && min_ray_sin_angle < 1))
    os << "min_ray_sin_angle must be in [0, 1) (got " << min_ray_sin_angle << ")";
  return os.str();
}

const char* CorrespondenceMethodName(CorrespondenceOptions::Method method) {
  return method == CorrespondenceOptions::Method::kPapers ? "papers" : "seeded";
}

bool ParseCorrespondenceMethod(const std::string& name, CorrespondenceOptions::Method* method) {
  using Method = CorrespondenceOptions::Method;
  if (name == "papers" || name == "paper") {
    *method = Method::kPapers;
  } else if (name == "seeded" || name == "fast") {
    *method = Method::kSeeded;
  } else {
    return false;
  }
  return true;
}

void CorrespondenceResult::Clear() {
  groups.clear();
  members.clear();
  member_xy.clear();
  nodes = 0;
  goals = 0;
  unknown_cameras = 0;
  unused_observations = 0;
}

MultiViewCorrespondence::MultiViewCorrespondence(const Rig& rig,
                                                 const CorrespondenceOptions& options)
    : rig_(rig), options_(options), projectors_(MakeProjectors(rig)) {
  const std::string error = options.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
  num_cameras_ = static_cast<int>(rig.cameras.size());
  OCELLI_CHECK_LE(num_cameras_, kMaxTriangulationViews);
  cam_begin_.resize(num_cameras_ + 1);
  // The angle of one pixel at the image centre (normalised coordinates per pixel).
  for (const Camera& cam : rig.cameras) {
    const Eigen::Vector2d c(0.5 * (cam.width - 1), 0.5 * (cam.height - 1));
    const double a = (cam.CamFromImg(c + Eigen::Vector2d(1, 0)) - cam.CamFromImg(c)).norm();
    rad_per_px_.push_back(std::isfinite(a) && a > 0 ? a : 0.0);
  }
  UpdateWidening();
}

void MultiViewCorrespondence::set_sigma_px(double sigma_px) {
  options_.sigma_px = sigma_px;
  UpdateWidening();
}

void MultiViewCorrespondence::UpdateWidening() {
  widening_per_mm_.assign(num_cameras_, 0.0);
  if (!(options_.sigma_px > 0) || !(options_.gate_sigmas > 0)) return;
  for (int c = 0; c < num_cameras_; ++c) {
    widening_per_mm_[c] = options_.gate_sigmas * options_.sigma_px * rad_per_px_[c] /
                          options_.goal_distance_threshold_mm;
  }
}

double MultiViewCorrespondence::Widening(int c, const Eigen::Vector3d& p) const {
  return std::max(1.0, widening_per_mm_[c] * (p - projectors_[c].center_in_world()).norm());
}

double MultiViewCorrespondence::Distance(int det, const Eigen::Vector3d& p) const {
  // RayPointDistance / Widening with one square root: the ray starts at the camera's
  // centre, so the range the widening needs is |p - origin| of the distance itself. This
  // runs for every candidate ray of every path.
  const Ray3d& ray = dets_[det].ray;
  const double range2 = (p - ray.origin).squaredNorm();
  const double perp2 = RayPointSquaredDistance(ray, p);
  const double k = widening_per_mm_[dets_[det].ref.rig_camera];
  const double w2 = k * k * range2;
  return std::sqrt(w2 > 1.0 ? perp2 / w2 : perp2);
}

double MultiViewCorrespondence::PairDistance(int a, int b, const RayPairClosest& pair) const {
  const double w = 0.5 * (Widening(dets_[a].ref.rig_camera, pair.midpoint) +
                          Widening(dets_[b].ref.rig_camera, pair.midpoint));
  return pair.distance / w;
}

const Ray3d& MultiViewCorrespondence::RayOf(const ObservationRef& ref) const {
  return dets_[cam_begin_[ref.rig_camera] + ref.observation].ray;
}

const Eigen::Vector2d& MultiViewCorrespondence::NormalizedOf(const ObservationRef& ref) const {
  return dets_[cam_begin_[ref.rig_camera] + ref.observation].xy;
}

void MultiViewCorrespondence::Prepare(const FrameSet& frame_set,
                                      std::span<const PredictedMarker> predicted,
                                      CorrespondenceResult* result) {
  result->Clear();
  predicted_ = predicted;
  id_index_.clear();
  for (int i = 0; i < static_cast<int>(predicted.size()); ++i) {
    OCELLI_CHECK_MSG(predicted[i].id.valid(), "predicted marker " << i << " has no id");
    id_index_.emplace_back(predicted[i].id.value, i);
  }
  std::sort(id_index_.begin(), id_index_.end());
  for (size_t i = 1; i < id_index_.size(); ++i) {
    OCELLI_CHECK_MSG(id_index_[i].first != id_index_[i - 1].first,
                     "predicted marker id " << id_index_[i].first << " appears twice");
  }
  dense_index_.clear();
  if (!id_index_.empty()) {
    // In unsigned arithmetic, which cannot overflow for any two ids; a table at most a
    // few times the number of markers.
    const uint64_t first = static_cast<uint64_t>(id_index_.front().first);
    const uint64_t width = static_cast<uint64_t>(id_index_.back().first) - first;
    if (width < 4 * id_index_.size() + 64) {
      dense_first_id_ = id_index_.front().first;
      dense_index_.assign(width + 1, -1);
      for (const auto& [id, i] : id_index_) dense_index_[static_cast<uint64_t>(id) - first] = i;
    }
  }

  // Frame-set cameras by rig index; cameras the rig does not know are ignored.
  for (const CameraObservations& co : frame_set.cameras) {
    if (rig_.IndexOf(co.camera_id) < 0) ++result->unknown_cameras;
  }
  dets_.clear();
  for (int c = 0; c < num_cameras_; ++c) {
    cam_begin_[c] = static_cast<int>(dets_.size());
    int f = -1;
    for (int k = 0; k < static_cast<int>(frame_set.cameras.size()); ++k) {
      if (frame_set.cameras[k].camera_id == rig_.cameras[c].camera_id) {
        f = k;
        break;
      }
    }
    if (f < 0) continue;
    const CameraProjector& proj = projectors_[c];
    const auto& obs = frame_set.cameras[f].observations;
    for (int o = 0; o < static_cast<int>(obs.size()); ++o) {
      Det d;
      d.xy = proj.CamFromImg(obs[o].uv_px);
      d.ray = proj.WorldRayOfNormalized(d.xy);
      d.ref = ObservationRef{c, f, o};
      if (obs[o].marker_id.valid()) d.estimate = EstimateOf(obs[o].marker_id);
      dets_.push_back(d);
    }
  }
  cam_begin_[num_cameras_] = static_cast<int>(dets_.size());

  // The detection of each estimated object in each camera. Two detections of one camera
  // carrying the same id (a 2-D tracker's mistake) leave the one nearer the prediction.
  estimate_det_.assign(predicted.size() * num_cameras_, -1);
  for (int i = 0; i < static_cast<int>(dets_.size()); ++i) {
    const Det& d = dets_[i];
    if (d.estimate < 0) continue;
    int& slot = estimate_det_[d.estimate * num_cameras_ + d.ref.rig_camera];
    if (slot < 0) {
      slot = i;
    } else {
      const Eigen::Vector3d& p = predicted[d.estimate].p_in_world;
      if (RayPointDistance(d.ray, p) < RayPointDistance(dets_[slot].ray, p)) slot = i;
    }
  }
  estimate_used_.assign(predicted.size(), 0);
  goals_.clear();
  goal_dets_.clear();
}

int MultiViewCorrespondence::EstimateOf(MarkerId id) const {
  if (!dense_index_.empty()) {
    // Unsigned: an id below the table's first wraps to a large offset.
    const uint64_t k = static_cast<uint64_t>(id.value) - static_cast<uint64_t>(dense_first_id_);
    return k < dense_index_.size() ? dense_index_[k] : -1;
  }
  auto it =
      std::lower_bound(id_index_.begin(), id_index_.end(), std::pair<int64_t, int>(id.value, -1));
  return it != id_index_.end() && it->first == id.value ? it->second : -1;
}

void MultiViewCorrespondence::AddRay(Path* path, int det) const {
  const Ray3d& r = dets_[det].ray;
  if (options_.method == CorrespondenceOptions::Method::kSeeded) {
    path->nearest.Add(r);
    for (int i = 0; i < path->n_rays && path->n_pairs == 0; ++i) {
      if (ClosestPointsOfRays(dets_[path->dets[i]].ray, r, options_.min_ray_sin_angle)) {
        path->n_pairs = 1;
      }
    }
    path->dets[path->n_rays++] = det;
    return;
  }
  for (int i = 0; i < path->n_rays; ++i) {
    const auto c = ClosestPointsOfRays(dets_[path->dets[i]].ray, r, options_.min_ray_sin_angle);
    if (c) {
      path->sum_midpoints += c->midpoint;
      ++path->n_pairs;
    }
  }
  path->dets[path->n_rays++] = det;
}

bool MultiViewCorrespondence::Intersection(const Path& path, int origin, Eigen::Vector3d* p) const {
  if (path.n_pairs > 0) {
    if (options_.method == CorrespondenceOptions::Method::kSeeded) {
      // Two rays at least min_ray_sin_angle apart make the normal matrix positive definite.
      *p = path.nearest.Solve();
      return p->allFinite();
    }
    *p = path.sum_midpoints / path.n_pairs;
    return true;
  }
  if (origin >= 0) {
    *p = predicted_[origin].p_in_world;
    return true;
  }
  return false;
}

double MultiViewCorrespondence::DistanceToPath(const Path& path, int origin, int det) const {
  Eigen::Vector3d p;
  if (Intersection(path, origin, &p)) return Distance(det, p);
  if (path.n_rays == 0) return options_.d_max_mm;  // the null object's first ray
  // The null object with rays but no valid pair yet: the closest approach to them.
  double best = kInf;
  for (int i = 0; i < path.n_rays; ++i) {
    const auto c =
        ClosestPointsOfRays(dets_[path.dets[i]].ray, dets_[det].ray, options_.min_ray_sin_angle);
    if (c) best = std::min(best, PairDistance(path.dets[i], det, *c));
  }
  return best;
}

bool MultiViewCorrespondence::EvaluateGoal(const Path& path, int origin, Goal* goal,
                                           bool rewards_at_goal) {
  goal->origin = origin;
  goal->total = path.total;
  goal->n_rays = path.n_rays;
  goal->mean_distance = kInf;
  if (path.n_rays == 0 || !Intersection(path, origin, &goal->p)) return false;
  double sum = 0, reward = 0;
  for (int i = 0; i < path.n_rays; ++i) {
    const double d = Distance(path.dets[i], goal->p);
    sum += d;
    if (rewards_at_goal) reward += Reward(d);
  }
  if (rewards_at_goal) {
    goal->total = reward + (num_cameras_ - path.n_rays) * Reward(options_.d_max_mm);
  }
  goal->mean_distance = sum / path.n_rays;
  const int n_min = origin >= 0 ? options_.n_min_cameras : options_.n_min_cameras_new;
  return path.n_rays > n_min && goal->mean_distance < options_.goal_distance_threshold_mm;
}

void MultiViewCorrespondence::Emit(const Goal& goal, CorrespondenceResult* result) {
  CorrespondenceGroup g;
  g.marker_id = goal.origin >= 0 ? predicted_[goal.origin].id : MarkerId::Invalid();
  g.begin = static_cast<int>(result->members.size());
  g.total_reward = goal.total;
  g.mean_distance_mm = goal.mean_distance;
  g.intersection = goal.p;
  int* first = goal_dets_.data() + goal.first_det;
  std::sort(first, first + goal.n_rays);  // dets are stored by rig camera
  for (int i = 0; i < goal.n_rays; ++i) {
    dets_[first[i]].used = true;
    result->members.push_back(dets_[first[i]].ref);
    result->member_xy.push_back(dets_[first[i]].xy);
  }
  g.end = static_cast<int>(result->members.size());
  if (goal.origin >= 0) estimate_used_[goal.origin] = 1;
  result->groups.push_back(g);
}

void MultiViewCorrespondence::PathOfNode(int node, Path* path) const {
  int chain[kMaxTriangulationViews];
  int n = 0;
  for (int k = node; k >= 0; k = tree_.node(k).parent) {
    if (tree_.node(k).payload.det >= 0) chain[n++] = tree_.node(k).payload.det;
  }
  path->n_rays = 0;
  path->n_pairs = 0;
  path->sum_midpoints.setZero();
  path->nearest.Clear();
  path->total = tree_.node(node).reward;
  for (int i = n - 1; i >= 0; --i) AddRay(path, chain[i]);
}

void MultiViewCorrespondence::ComputePapers(CorrespondenceResult* result) {
  // 1) The initial nodes: every estimated object and the null object, reward zero.
  tree_.Clear();
  for (int i = 0; i < static_cast<int>(predicted_.size()); ++i) {
    tree_.Add(-1, Choice{-1, i}, 0.0, 0.0);
  }
  tree_.Add(-1, Choice{}, 0.0, 0.0);
  const double rho_phi = Reward(options_.d_max_mm);
  Path path;
  Goal goal;
  int origin = -1;  // of the node being expanded
  BestFirstOptions search;
  search.max_goals = options_.max_goals;
  const BestFirstStats stats = RunBestFirstSearch(
      tree_, num_cameras_, search,
      [&](int32_t n, auto&& add) {
        // 3), 4) Children in camera c with their reward.
        const Tree::Node parent = tree_.node(n);
        const int c = parent.depth;
        origin = parent.payload.origin;
        PathOfNode(n, &path);
        auto child = [&](int det) {
          add(Choice{det, origin}, det >= 0 ? Reward(DistanceToPath(path, origin, det)) : rho_phi);
        };
        if (origin >= 0) {
          child(estimate_det_[origin * num_cameras_ + c]);  // its id's detection, or phi
        } else {
          for (int d = cam_begin_[c]; d < cam_begin_[c + 1]; ++d) child(d);
          child(-1);
        }
      },
      [&](int32_t, const Choice& choice, double total) {
        // 5) A goal at the last camera: kept if it counts.
        Path p = path;
        if (choice.det >= 0) AddRay(&p, choice.det);
        p.total = total;
        goal.first_det = static_cast<int>(goal_dets_.size());
        if (EvaluateGoal(p, origin, &goal)) {
          goal_dets_.insert(goal_dets_.end(), p.dets, p.dets + p.n_rays);
          goals_.push_back(goal);
        }
      });
  result->nodes = tree_.size();
  result->goals = stats.goals;

  // 7) The valid goals, greedily by total reward, each detection and object once.
  order_.resize(goals_.size());
  for (size_t i = 0; i < goals_.size(); ++i) order_[i] = static_cast<int>(i);
  std::stable_sort(order_.begin(), order_.end(), [this](int a, int b) {
    if (goals_[a].total != goals_[b].total) return goals_[a].total > goals_[b].total;
    return (goals_[a].origin >= 0) > (goals_[b].origin >= 0);
  });
  for (int gi : order_) {
    const Goal& g = goals_[gi];
    if (g.origin >= 0 && estimate_used_[g.origin]) continue;
    bool free = true;
    for (int i = 0; i < g.n_rays && free; ++i) free = !dets_[goal_dets_[g.first_det + i]].used;
    if (free) Emit(g, result);
  }
}

void MultiViewCorrespondence::CompletePath(Path* path, int a, int b, int origin) const {
  const double d_max = options_.d_max_mm;
  const double rho_phi = Reward(d_max);
  for (int c = 0; c < num_cameras_; ++c) {
    if (c == a || c == b) continue;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Intersection(*path, origin, &p);  // a valid pair exists
    // Cheap pre-test in normalised coordinates: a ray within d_max of p has
    // |xy - xy_p| <= d_max |(xy_p, 1)| / (z - d_max) (see docs/reconstruction.md).
    const CameraProjector& proj = projectors_[c];
    const Eigen::Vector3d pc = proj.rotation() * p + proj.cam_from_world().col(3);
    // This camera's d_max in mm at p.
    const double d_max_c = d_max * Widening(c, p);
    const bool far = pc.z() > 2 * d_max_c;
    Eigen::Vector2d xy_p = Eigen::Vector2d::Zero();
    double r2 = kInf;
    if (far) {
      xy_p = pc.head<2>() / pc.z();
      const double r = d_max_c * std::sqrt(1.0 + xy_p.squaredNorm()) / (pc.z() - d_max_c);
      r2 = r * r;
    }
    int best_det = -1;
    double best_d = d_max;
    for (int k = cam_begin_[c]; k < cam_begin_[c + 1]; ++k) {
      if (dets_[k].used) continue;
      if (origin >= 0 && dets_[k].estimate >= 0 && dets_[k].estimate != origin) continue;
      if ((dets_[k].xy - xy_p).squaredNorm() > r2) continue;
      const double d = Distance(k, p);
      if (d < best_d || (d == best_d && best_det < 0)) {
        best_d = d;
        best_det = k;
      }
    }
    if (best_det >= 0) {
      path->total += Reward(best_d);
      AddRay(path, best_det);
    } else {
      path->total += rho_phi;
    }
  }
}

bool MultiViewCorrespondence::AnchoredGoal(int e, Goal* best) {
  // Rays near the prediction, carrying no other estimated object's id.
  const Eigen::Vector3d& pred = predicted_[e].p_in_world;
  const double gate = options_.anchor_distance_mm;
  auto candidate = [&](int k) {
    const Det& d = dets_[k];
    return !d.used && (d.estimate < 0 || d.estimate == e) && Distance(k, pred) <= gate;
  };
  bool have = false;
  Path path;
  Goal goal;
  for (int a = 0; a < num_cameras_; ++a) {
    for (int s = cam_begin_[a]; s < cam_begin_[a + 1]; ++s) {
      if (!candidate(s)) continue;
      for (int b = a + 1; b < num_cameras_; ++b) {
        for (int t = cam_begin_[b]; t < cam_begin_[b + 1]; ++t) {
          if (!candidate(t)) continue;
          const auto pair =
              ClosestPointsOfRays(dets_[s].ray, dets_[t].ray, options_.min_ray_sin_angle);
          if (!pair || PairDistance(s, t, *pair) > options_.d_max_mm ||
              (pair->midpoint - pred).norm() > gate * Widening(a, pred))
            continue;
          path = Path{};
          path.total += Reward(DistanceToPath(path, e, s));
          AddRay(&path, s);
          path.total += Reward(DistanceToPath(path, e, t));
          AddRay(&path, t);
          CompletePath(&path, a, b, e);
          goal.first_det = static_cast<int>(goal_dets_.size());
          if (EvaluateGoal(path, e, &goal) && (!have || goal.total > best->total)) {
            goal_dets_.insert(goal_dets_.end(), path.dets, path.dets + path.n_rays);
            *best = goal;
            have = true;
          }
        }
      }
    }
  }
  return have;
}

void MultiViewCorrespondence::ComputeSeeded(CorrespondenceResult* result) {
  const double rho_phi = Reward(options_.d_max_mm);
  const double d_max = options_.d_max_mm;
  Path path;
  Goal goal;
  int grown = 0, reached = 0;
  // (1) Estimated objects: the unique path of each, its goal taken when valid. A goal
  // that misses the distance threshold loses its farthest ray while it has more than
  // n_min + 1 (a 2-D track that took another marker's detection), the dropped
  // detections left for the new markers. The path has one child per camera, so its
  // rewards decide nothing: they are measured at the goal's p(M), in the pass that tests
  // the goal, instead of at a p(M) solved again after each ray (which was two fifths of
  // the correspondence's time at 100 markers x 16 cameras).
  int dropped[kMaxTriangulationViews];
  for (int e = 0; e < static_cast<int>(predicted_.size()); ++e) {
    int n_dropped = 0;
    bool valid = false;
    while (true) {
      path = Path{};
      for (int c = 0; c < num_cameras_; ++c) {
        const int det = estimate_det_[e * num_cameras_ + c];
        if (det >= 0 && std::find(dropped, dropped + n_dropped, det) == dropped + n_dropped) {
          AddRay(&path, det);
        }
      }
      ++grown;
      ++reached;
      goal.first_det = static_cast<int>(goal_dets_.size());
      valid = EvaluateGoal(path, e, &goal, /*rewards_at_goal=*/true);
      if (valid || !options_.drop_estimated_outliers || path.n_rays <= options_.n_min_cameras + 1 ||
          !std::isfinite(goal.mean_distance)) {
        break;
      }
      int worst = -1;
      double worst_d = -1;
      for (int i = 0; i < path.n_rays; ++i) {
        const double d = Distance(path.dets[i], goal.p);
        if (d > worst_d) {
          worst_d = d;
          worst = path.dets[i];
        }
      }
      dropped[n_dropped++] = worst;
    }
    if (valid) {
      goal_dets_.insert(goal_dets_.end(), path.dets, path.dets + path.n_rays);
      Emit(goal, result);
    }
  }
  // (1b) An estimated object without a valid goal (its 2-D tracks lost their ids, e.g.
  // restarted in several cameras at once) takes the best path of rays near its
  // prediction, with its own n_min: a marker seen again by 2 cameras keeps its id.
  if (options_.anchor_distance_mm > 0) {
    for (int e = 0; e < static_cast<int>(predicted_.size()); ++e) {
      if (estimate_used_[e]) continue;
      Goal anchored;
      if (AnchoredGoal(e, &anchored)) Emit(anchored, result);
    }
  }

  // (2) New markers grown from seed ray pairs among the unused detections.
  Goal best;
  for (int a = 0; a < num_cameras_; ++a) {
    for (int s = cam_begin_[a]; s < cam_begin_[a + 1]; ++s) {
      if (dets_[s].used) continue;
      for (int b = a + 1; b < num_cameras_ && !dets_[s].used; ++b) {
        bool have_best = false;
        for (int t = cam_begin_[b]; t < cam_begin_[b + 1]; ++t) {
          if (dets_[t].used) continue;
          const auto pair =
              ClosestPointsOfRays(dets_[s].ray, dets_[t].ray, options_.min_ray_sin_angle);
          if (!pair) continue;
          const double pair_d = PairDistance(s, t, *pair);
          if (pair_d > d_max) continue;
          path = Path{};
          path.total = rho_phi;  // the first ray has no reference: d = d_max
          AddRay(&path, s);
          path.total += Reward(pair_d);
          AddRay(&path, t);
          ++grown;
          CompletePath(&path, a, b, -1);
          ++reached;
          goal.first_det = static_cast<int>(goal_dets_.size());
          if (EvaluateGoal(path, -1, &goal) && (!have_best || goal.total > best.total)) {
            goal_dets_.insert(goal_dets_.end(), path.dets, path.dets + path.n_rays);
            best = goal;
            have_best = true;
          }
        }
        if (have_best) Emit(best, result);
      }
    }
  }
  result->nodes = grown;
  result->goals = reached;
}

void MultiViewCorrespondence::AdoptOrphans(CorrespondenceResult* result) {
  if (!(options_.adopt_distance_mm > 0)) return;
  members_swap_.clear();
  xy_swap_.clear();
  int slot[kMaxTriangulationViews];
  for (CorrespondenceGroup& g : result->groups) {
    for (int c = 0; c < num_cameras_; ++c) slot[c] = -1;
    for (int m = g.begin; m < g.end; ++m) slot[result->members[m].rig_camera] = m;
    const int begin = static_cast<int>(members_swap_.size());
    for (int c = 0; c < num_cameras_; ++c) {
      if (slot[c] >= 0) {
        members_swap_.push_back(result->members[slot[c]]);
        xy_swap_.push_back(result->member_xy[slot[c]]);
        continue;
      }
      if (!g.marker_id.valid()) continue;
      int best = -1;
      double best_d = options_.adopt_distance_mm;
      for (int k = cam_begin_[c]; k < cam_begin_[c + 1]; ++k) {
        if (dets_[k].used || dets_[k].estimate >= 0) continue;
        const double d = Distance(k, g.intersection);
        if (d < best_d) {
          best_d = d;
          best = k;
        }
      }
      if (best >= 0) {
        dets_[best].used = true;
        members_swap_.push_back(dets_[best].ref);
        xy_swap_.push_back(dets_[best].xy);
      }
    }
    g.begin = begin;
    g.end = static_cast<int>(members_swap_.size());
  }
  std::swap(result->members, members_swap_);
  std::swap(result->member_xy, xy_swap_);
}

void MultiViewCorrespondence::Compute(const FrameSet& frame_set,
                                      std::span<const PredictedMarker> predicted,
                                      CorrespondenceResult* result) {
  Prepare(frame_set, predicted, result);
  if (options_.method == CorrespondenceOptions::Method::kPapers) {
    ComputePapers(result);
  } else {
    ComputeSeeded(result);
  }
  AdoptOrphans(result);
  for (const Det& d : dets_) result->unused_observations += d.used ? 0 : 1;
}

}  // namespace ocelli
