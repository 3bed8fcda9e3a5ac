#include "ocelli/recon/reconstructor.h"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "ocelli/util/check.h"

namespace ocelli {

std::string ReconstructorOptions::Validate() const {
  std::ostringstream os;
  const std::string t = triangulation.Validate();
  if (!t.empty())
    os << "triangulation: " << t;
  else if (!(reprojection_sigmas >= 0))
    os << "reprojection_sigmas must be >= 0 (got " << reprojection_sigmas << ")";
  else if (!(max_reprojection_error_px > 0))
    os << "max_reprojection_error_px must be > 0 (got " << max_reprojection_error_px << ")";
  else if (min_cameras < 2)
    os << "min_cameras must be >= 2 (got " << min_cameras << ")";
  return os.str();
}

void ReconstructionResult::Clear() {
  markers.clear();
  group_of_marker.clear();
  member_inlier.clear();
  rejected_observations = 0;
  failed_groups = 0;
  failed_sum_sq_px2 = 0;
  failed_dof = 0;
}

Reconstructor::Reconstructor(const Rig& rig, const ReconstructorOptions& options)
    : rig_(rig), options_(options), projectors_(MakeProjectors(rig)) {
  const std::string error = options.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
}

void Reconstructor::Reconstruct(const FrameSet& frame_set, const CorrespondenceResult& corr,
                                ReconstructionResult* result) const {
  result->Clear();
  result->member_inlier.assign(corr.members.size(), 0);
  std::array<const CameraProjector*, kMaxTriangulationViews> views;
  std::array<Eigen::Vector2d, kMaxTriangulationViews> uv, xy;
  std::array<int, kMaxTriangulationViews> member;
  for (int g = 0; g < static_cast<int>(corr.groups.size()); ++g) {
    const CorrespondenceGroup& group = corr.groups[g];
    int n = 0;
    for (int m = group.begin; m < group.end && n < kMaxTriangulationViews; ++m) {
      const ObservationRef& ref = corr.members[m];
      views[n] = &projectors_[ref.rig_camera];
      uv[n] = frame_set.cameras[ref.frame_camera].observations[ref.observation].uv_px;
      xy[n] = corr.member_xy[m];
      member[n] = m;
      ++n;
    }
    bool ok = false;
    TriangulatedPoint point;
    double first_sum_sq = 0;
    int first_dof = 0;
    const double limit = std::max(options_.max_reprojection_error_px,
                                  options_.reprojection_sigmas * options_.triangulation.sigma_px);
    // LM starts at the correspondence's p(M): for the seeded form the least-squares point
    // of these very rays, which the triangulation would otherwise solve for again. After
    // an outlier is dropped it starts from the remaining rays.
    const Eigen::Vector3d* start = &group.intersection;
    while (n >= options_.min_cameras) {
      auto r = TriangulatePoint(std::span(views.data(), n), std::span(uv.data(), n),
                                std::span(xy.data(), n), options_.triangulation, start);
      if (!r.ok() && start) {  // p(M) behind a camera (it is not LM's minimum): the rays'
        r = TriangulatePoint(std::span(views.data(), n), std::span(uv.data(), n),
                             std::span(xy.data(), n), options_.triangulation);
      }
      start = nullptr;
      if (!r.ok()) break;
      point = *r;
      if (first_dof == 0) {
        first_dof = 2 * point.n_views - 3;
        first_sum_sq = point.n_views * point.rms_px * point.rms_px;
      }
      // The worst reprojection error; drop that observation while it is an outlier.
      if (!(point.worst_sq_error_px2 > limit * limit)) {
        ok = true;
        break;
      }
      const int worst = point.worst_view;
      ++result->rejected_observations;
      for (int i = worst; i + 1 < n; ++i) {
        views[i] = views[i + 1];
        uv[i] = uv[i + 1];
        xy[i] = xy[i + 1];
        member[i] = member[i + 1];
      }
      --n;
    }
    if (!ok) {
      ++result->failed_groups;
      if (first_dof > 0 && std::isfinite(first_sum_sq)) {
        result->failed_sum_sq_px2 += first_sum_sq;
        result->failed_dof += first_dof;
      }
      continue;
    }
    Marker3d marker;
    marker.id = group.marker_id;
    marker.p_in_world = point.p_in_world;
    marker.covariance = point.covariance;
    marker.n_cameras = point.n_views;
    marker.residual_px = point.rms_px;
    marker.predicted = false;
    result->markers.push_back(marker);
    result->group_of_marker.push_back(g);
    for (int i = 0; i < n; ++i) result->member_inlier[member[i]] = 1;
  }
}

}  // namespace ocelli
