#include "ocelli/calib/world_frame.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "ocelli/geometry/triangulation.h"

namespace ocelli {

std::string LFrameSpec::Validate() const {
  if (markers_mm.size() < 3 || markers_mm.size() > 6) return "an L-frame has 3 to 6 markers";
  for (size_t i = 0; i < markers_mm.size(); ++i) {
    for (size_t j = i + 1; j < markers_mm.size(); ++j) {
      if ((markers_mm[i] - markers_mm[j]).norm() < 20) return "two markers closer than 20 mm";
    }
  }
  return "";
}

Result<PointAlignment> AlignPoints(const std::vector<Eigen::Vector3d>& source,
                                   const std::vector<Eigen::Vector3d>& target) {
  if (source.size() != target.size()) {
    return Status::InvalidArgument("alignment: " + std::to_string(source.size()) +
                                   " measured points, " + std::to_string(target.size()) +
                                   " known ones");
  }
  const int n = static_cast<int>(source.size());
  if (n < 3) return Status::Degenerate("alignment needs >= 3 points, got " + std::to_string(n));
  Eigen::Matrix3Xd S(3, n), T(3, n);
  for (int i = 0; i < n; ++i) {
    S.col(i) = source[i];
    T.col(i) = target[i];
  }
  // On a line: the centred points' second singular value vanishes.
  const Eigen::Matrix3Xd Sc = S.colwise() - S.rowwise().mean();
  Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(Sc);
  if (svd.singularValues()(1) < 1e-6 * std::max(1.0, svd.singularValues()(0))) {
    return Status::Degenerate("alignment: the points lie on one line");
  }
  const Eigen::Matrix4d M = Eigen::umeyama(S, T, false);
  PointAlignment a;
  a.target_from_source = Rigid3d::FromMatrix4(M);
  double s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double e = (a.target_from_source * source[i] - target[i]).norm();
    s2 += e * e;
    a.worst_mm = std::max(a.worst_mm, e);
  }
  a.rms_mm = std::sqrt(s2 / n);
  a.source_of_target.resize(n);
  std::iota(a.source_of_target.begin(), a.source_of_target.end(), 0);
  return a;
}

Result<PointAlignment> AlignUnlabelled(const std::vector<Eigen::Vector3d>& source,
                                       const std::vector<Eigen::Vector3d>& target) {
  const size_t m = target.size();
  if (source.size() < m) {
    return Status::Degenerate("found " + std::to_string(source.size()) + " markers, need " +
                              std::to_string(m));
  }
  if (source.size() > 8) return Status::InvalidArgument("more than 8 markers to label");
  std::vector<int> idx(source.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::optional<PointAlignment> best;
  // Every ordered choice of m sources (permutations of all, prefixes deduplicated by
  // skipping permutations whose tail is not sorted).
  do {
    if (!std::is_sorted(idx.begin() + m, idx.end())) continue;
    std::vector<Eigen::Vector3d> s(m);
    for (size_t k = 0; k < m; ++k) s[k] = source[idx[k]];
    Result<PointAlignment> a = AlignPoints(s, target);
    if (!a.ok()) continue;
    if (!best || a->rms_mm < best->rms_mm) {
      best = *a;
      best->source_of_target.assign(idx.begin(), idx.begin() + m);
    }
  } while (std::next_permutation(idx.begin(), idx.end()));
  if (!best) return Status::Degenerate("alignment: no assignment of the markers fits");
  return *best;
}

std::vector<Eigen::Vector3d> TriangulateBlobs(
    const Rig& rig, const std::vector<std::vector<Eigen::Vector2d>>& blobs_px, double tol_px,
    int min_cameras, double merge_mm) {
  const int nc = static_cast<int>(rig.cameras.size());
  min_cameras = std::min(min_cameras, nc);
  std::vector<Eigen::Vector3d> out;
  for (int a = 0; a < nc; ++a) {
    for (int b = a + 1; b < nc; ++b) {
      for (const Eigen::Vector2d& ua : blobs_px[a]) {
        for (const Eigen::Vector2d& ub : blobs_px[b]) {
          const auto mid = ClosestPointsOfRays(rig.cameras[a].WorldRayFromImg(ua),
                                               rig.cameras[b].WorldRayFromImg(ub), 1e-3);
          if (!mid || mid->distance > 20) continue;
          // The cameras that see a blob where it projects.
          std::vector<Matrix34d> P;
          std::vector<Eigen::Vector2d> xy;
          for (int c = 0; c < nc; ++c) {
            const auto uv = rig.cameras[c].ImgFromWorld(mid->midpoint);
            if (!uv) continue;
            const Eigen::Vector2d* nearest = nullptr;
            double dn = tol_px * 4;  // the midpoint of two rays is a rough guess
            for (const Eigen::Vector2d& u : blobs_px[c]) {
              if ((u - *uv).norm() < dn) {
                dn = (u - *uv).norm();
                nearest = &u;
              }
            }
            if (!nearest) continue;
            P.push_back(rig.cameras[c].cam_from_world.ToMatrix3x4());
            xy.push_back(rig.cameras[c].CamFromImg(*nearest));
          }
          if (static_cast<int>(P.size()) < min_cameras) continue;
          Result<Eigen::Vector3d> X = TriangulateDlt(P, xy);
          if (!X.ok()) continue;
          // Every view must agree to tol_px.
          bool agree = true;
          for (size_t k = 0; k < P.size() && agree; ++k) {
            const Eigen::Vector3d q = P[k] * X->homogeneous();
            agree = (q.hnormalized() - xy[k]).norm() * rig.cameras[0].CalibrationMatrix()(0, 0) <
                    tol_px * 3;
          }
          if (!agree) continue;
          bool dup = false;
          for (const Eigen::Vector3d& p : out) dup = dup || (p - *X).norm() < merge_mm;
          if (!dup) out.push_back(*X);
        }
      }
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> FloorBoardCornersInWorld(const ChessboardSpec& board) {
  const Eigen::Vector3d centre(0.5 * (board.squares_x - 2) * board.square_mm,
                               0.5 * (board.squares_y - 2) * board.square_mm, 0);
  std::vector<Eigen::Vector3d> out = board.CornersInBoard();
  for (Eigen::Vector3d& p : out) p -= centre;
  return out;
}

Rig TransformRig(const Rig& rig, const Rigid3d& new_from_old, const std::string& note) {
  Rig out = rig;
  const Rigid3d old_from_new = new_from_old.Inverse();
  for (Camera& cam : out.cameras) cam.cam_from_world = cam.cam_from_world * old_from_new;
  out.world_frame = note;
  return out;
}

}  // namespace ocelli
