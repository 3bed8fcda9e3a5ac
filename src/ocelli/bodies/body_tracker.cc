#include "ocelli/bodies/body_tracker.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond ExpRotation(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a));
}

Eigen::Vector3d LogRotation(const Eigen::Quaterniond& q) {
  Eigen::AngleAxisd aa(q.normalized());
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > M_PI) angle -= 2 * M_PI;
  return angle * axis;
}

using Clock = std::chrono::steady_clock;
double Us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

}  // namespace

std::string BodyTrackerOptions::Validate() const {
  if (std::string e = identify.Validate(); !e.empty()) return "identify: " + e;
  if (!(sigma_px > 0)) return "sigma_px must be > 0";
  if (max_refine_iterations < 0) return "max_refine_iterations must be >= 0";
  if (!(max_observation_error_px > 0)) return "max_observation_error_px must be > 0";
  if (!(max_predict_s >= 0)) return "max_predict_s must be >= 0";
  if (!(search_interval_s >= 0)) return "search_interval_s must be >= 0";
  if (marker_id_base < 0) return "marker_id_base must be >= 0";
  if (marker_ids_per_body < 1) return "marker_ids_per_body must be >= 1";
  return "";
}

BodyTracker::BodyTracker(const Rig& rig, const std::vector<BodyDefinition>& bodies,
                         const BodyTrackerOptions& options)
    : rig_(rig), bodies_(bodies), options_(options), identifier_(bodies, options.identify) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "BodyTrackerOptions: " << e);
  const std::string b = CheckBodySet(bodies);
  OCELLI_CHECK_MSG(b.empty(), "bodies: " << b);
  for (const BodyDefinition& d : bodies_) {
    OCELLI_CHECK_MSG(static_cast<int64_t>(d.markers_mm.size()) <= options.marker_ids_per_body,
                     "body " << d.name << " has more markers than marker_ids_per_body");
  }
  projectors_ = MakeProjectors(rig_);
  states_.resize(bodies_.size());
}

void BodyTracker::EstimatePose(int body, const BodyMatch& match,
                               const std::vector<Marker3d>& markers, BodyPose* pose) {
  const BodyDefinition& def = bodies_[body];
  const int n = static_cast<int>(def.markers_mm.size());
  // At most max_markers (16) columns: on the stack.
  using Points = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 16>;
  OCELLI_CHECK_LE(match.n_markers, 16);
  Points src(3, match.n_markers), dst(3, match.n_markers);
  int c = 0;
  for (int i = 0; i < n; ++i) {
    const int p = match.point_of_marker[i];
    if (p < 0) continue;
    src.col(c) = def.markers_mm[i];
    dst.col(c) = points_[p];
    ++c;
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, false);
  Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  Eigen::Vector3d t = T.topRightCorner<3, 1>();

  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  bool refined = false;
  Matrix6d H = Matrix6d::Zero();
  if (options_.refine_2d && !obs_.empty()) {
    // The observations of the matched markers; the first pass (at the Kabsch pose) drops
    // those too far from their marker's projection. Each pass accumulates the normal
    // equations at the current pose and takes one Gauss-Newton step. The Kabsch pose is
    // within a few hundredths of a mm and degree of the optimum, where the problem is
    // linear to far below the noise: one step reaches it (max_refine_iterations = 1), and
    // the covariance uses the H of the last pass.
    uses_.clear();
    for (int i = 0; i < n; ++i) {
      const int p = match.point_of_marker[i];
      if (p < 0) continue;
      for (int k = obs_start_[p]; k < obs_start_[p + 1]; ++k) uses_.push_back({i, k});
    }
    const int passes = std::max(options_.max_refine_iterations, 1);
    for (int pass = 0; pass < passes && uses_.size() >= 6; ++pass) {
      H.setZero();
      Vector6d g = Vector6d::Zero();
      size_t kept = 0;
      for (size_t u = 0; u < uses_.size(); ++u) {
        const Obs& o = obs_[uses_[u].second];
        const Eigen::Vector3d rx = R * def.markers_mm[uses_[u].first];
        Eigen::Vector2d uv;
        Matrix23d J;
        if (!projectors_[o.camera].ProjectWithJacobian(rx + t, &uv, &J)) continue;
        const Eigen::Vector2d r = o.uv - uv;
        if (pass == 0 && r.norm() > options_.max_observation_error_px) continue;
        uses_[kept++] = uses_[u];
        Eigen::Matrix<double, 2, 6> A;
        A.leftCols<3>() = -J * Skew(rx);
        A.rightCols<3>() = J;
        H.noalias() += A.transpose() * A;
        g.noalias() += A.transpose() * r;
      }
      uses_.resize(kept);
      if (kept < 6 || options_.max_refine_iterations == 0) break;
      Eigen::LDLT<Matrix6d> ldlt(H);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12)) break;
      const Vector6d d = ldlt.solve(g);
      if (!d.allFinite()) break;
      R = ExpRotation(d.head<3>()).toRotationMatrix() * R;
      t += d.tail<3>();
      refined = true;
    }
  }
  Matrix6d cov = Matrix6d::Zero();
  if (refined) {
    Eigen::LDLT<Matrix6d> ldlt(H);
    if (ldlt.info() == Eigen::Success && ldlt.vectorD().minCoeff() > 1e-12)
      cov = options_.sigma_px * options_.sigma_px * ldlt.solve(Matrix6d::Identity());
  } else {
    // From the points' covariances: p_i = R x_i + t, d p_i = [-[R x_i]x, I] (dtheta, dt).
    Matrix6d info = Matrix6d::Zero();
    for (int i = 0; i < n; ++i) {
      const int p = match.point_of_marker[i];
      if (p < 0) continue;
      Eigen::Matrix3d C = markers[p].covariance;
      const double s = options_.identify.default_point_sd_mm;
      if (!(C.trace() > 0)) C = s * s * Eigen::Matrix3d::Identity();
      Eigen::Matrix<double, 3, 6> B;
      B.leftCols<3>() = -Skew(R * def.markers_mm[i]);
      B.rightCols<3>() = Eigen::Matrix3d::Identity();
      info += B.transpose() * C.inverse() * B;
    }
    Eigen::LDLT<Matrix6d> ldlt(info);
    if (ldlt.info() == Eigen::Success && ldlt.vectorD().minCoeff() > 1e-12)
      cov = ldlt.solve(Matrix6d::Identity());
  }
  double sse = 0;
  pose->marker_ids.assign(n, MarkerId::Invalid());
  for (int i = 0; i < n; ++i) {
    const int p = match.point_of_marker[i];
    if (p < 0) continue;
    sse += (R * def.markers_mm[i] + t - points_[p]).squaredNorm();
  }
  pose->name = def.name;
  pose->world_from_body_rotation = Eigen::Quaterniond(R).normalized();
  pose->world_from_body_translation = t;
  pose->covariance = cov;
  pose->rmse_mm = std::sqrt(sse / std::max(match.n_markers, 1));
  pose->n_markers = match.n_markers;
  pose->predicted = false;
}

const std::vector<BodyPose>& BodyTracker::Process(const FrameSet& frame_set, double time_s,
                                                  std::vector<Marker3d>* markers) {
  const Clock::time_point t0 = Clock::now();
  poses_.clear();
  const int np = static_cast<int>(markers->size());
  points_.resize(np);
  sd_.resize(np);
  point_of_id_.clear();
  for (int i = 0; i < np; ++i) {
    const Marker3d& m = (*markers)[i];
    if (m.predicted) {
      points_[i] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    } else {
      points_[i] = m.p_in_world;
    }
    sd_[i] = std::sqrt(std::max(m.covariance.trace(), 0.0));
    point_of_id_.emplace_back(m.id.value, i);
  }
  // The 3-D tracker's markers come ordered by id.
  if (!std::is_sorted(point_of_id_.begin(), point_of_id_.end()))
    std::sort(point_of_id_.begin(), point_of_id_.end());
  identifier_.SetPoints(points_, sd_);
  used_.assign(np, 0);
  const int nb = static_cast<int>(bodies_.size());
  std::vector<BodyMatch>& matches = matches_;
  matches.resize(nb);
  std::vector<char>& found = found_;
  found.assign(nb, 0);
  // Tracked bodies first (their priors are cheap and take their own points), then the rest.
  for (int pass = 0; pass < 2; ++pass) {
    for (int b = 0; b < nb; ++b) {
      State& s = states_[b];
      const bool tracked = s.tracked && !s.track_ids.empty();
      if ((pass == 0) != tracked) continue;
      if (pass == 1) {
        // A body lost (or never seen) is searched for at most every search_interval_s:
        // an absent body costs a full search, and would cost it every frame set.
        if (time_s - s.last_search_s < options_.search_interval_s) continue;
        s.last_search_s = time_s;
      }
      prior_.assign(bodies_[b].markers_mm.size(), -1);
      for (size_t k = 0; k < s.track_ids.size() && k < prior_.size(); ++k) {
        if (!s.track_ids[k].valid()) continue;
        auto it = std::lower_bound(point_of_id_.begin(), point_of_id_.end(),
                                   std::make_pair(s.track_ids[k].value, -1));
        if (it != point_of_id_.end() && it->first == s.track_ids[k].value) prior_[k] = it->second;
      }
      found[b] =
          identifier_.Identify(b, pass == 0 ? std::span<const int>(prior_) : std::span<const int>(),
                               &used_, &matches[b]);
    }
  }
  const Clock::time_point t1 = Clock::now();
  // The 2-D observations of the points the bodies took (by the 3-D marker id each was
  // triangulated into).
  obs_.clear();
  obs_start_.assign(np + 1, 0);
  if (options_.refine_2d) {
    // Bucketed by point (a counting sort): EstimatePose takes a point's range.
    for (const CameraObservations& co : frame_set.cameras) {
      const int c = rig_.IndexOf(co.camera_id);
      if (c < 0) continue;
      for (const Observation2d& o : co.observations) {
        if (!o.marker_id.valid()) continue;
        auto it = std::lower_bound(point_of_id_.begin(), point_of_id_.end(),
                                   std::make_pair(o.marker_id.value, -1));
        if (it == point_of_id_.end() || it->first != o.marker_id.value || !used_[it->second])
          continue;
        obs_.push_back({it->second, c, o.uv_px});
        ++obs_start_[it->second + 1];
      }
    }
    for (int i = 0; i < np; ++i) obs_start_[i + 1] += obs_start_[i];
    obs_sorted_.resize(obs_.size());
    std::vector<int>& fill = fill_;
    fill.assign(obs_start_.begin(), obs_start_.end() - 1);
    for (const Obs& o : obs_) obs_sorted_[fill[o.point]++] = o;
    obs_.swap(obs_sorted_);
  }
  for (int b = 0; b < nb; ++b) {
    State& s = states_[b];
    BodyPose pose;
    if (found[b]) {
      EstimatePose(b, matches[b], *markers, &pose);
      const double dt = time_s - s.last_seen_s;
      if (s.tracked && dt > 0 && dt <= options_.max_predict_s) {
        s.velocity_mm_per_s = (pose.world_from_body_translation - s.translation) / dt;
        s.angular_rad_per_s =
            LogRotation(pose.world_from_body_rotation * s.rotation.conjugate()) / dt;
      } else {
        s.velocity_mm_per_s.setZero();
        s.angular_rad_per_s.setZero();
      }
      s.tracked = true;
      s.last_seen_s = time_s;
      s.rotation = pose.world_from_body_rotation;
      s.translation = pose.world_from_body_translation;
      s.track_ids.assign(bodies_[b].markers_mm.size(), MarkerId::Invalid());
      for (size_t k = 0; k < s.track_ids.size(); ++k) {
        const int p = matches[b].point_of_marker[k];
        if (p < 0) continue;
        s.track_ids[k] = (*markers)[p].id;
        pose.marker_ids[k] =
            options_.rename_markers ? BodyMarkerId(b, static_cast<int>(k)) : (*markers)[p].id;
      }
      poses_.push_back(pose);
    } else if (s.tracked && time_s - s.last_seen_s <= options_.max_predict_s) {
      const double dt = time_s - s.last_seen_s;
      pose.name = bodies_[b].name;
      pose.world_from_body_rotation =
          (ExpRotation(s.angular_rad_per_s * dt) * s.rotation).normalized();
      pose.world_from_body_translation = s.translation + s.velocity_mm_per_s * dt;
      pose.predicted = true;
      pose.n_markers = 0;
      pose.marker_ids.assign(bodies_[b].markers_mm.size(), MarkerId::Invalid());
      poses_.push_back(pose);
    } else {
      s.tracked = false;
    }
  }
  // Rename after all poses: EstimatePose looks the 2-D observations up by tracker id.
  if (options_.rename_markers) {
    for (int b = 0; b < nb; ++b) {
      if (!found[b]) continue;
      for (size_t k = 0; k < matches[b].point_of_marker.size(); ++k) {
        const int p = matches[b].point_of_marker[k];
        if (p >= 0) (*markers)[p].id = BodyMarkerId(b, static_cast<int>(k));
      }
    }
  }
  const Clock::time_point t2 = Clock::now();
  timing_ = {Us(t0, t1), Us(t1, t2)};
  return poses_;
}

}  // namespace ocelli
