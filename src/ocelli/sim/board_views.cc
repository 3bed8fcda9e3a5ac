#include "ocelli/sim/board_views.h"

#include <algorithm>
#include <cmath>

#include "ocelli/util/random_draws.h"

namespace ocelli {

namespace {
constexpr double kDeg = M_PI / 180;
}  // namespace

Eigen::Vector3d BoardCentreInBoard(const ChessboardSpec& b) {
  return Eigen::Vector3d(0.5 * (b.squares_x - 2) * b.square_mm,
                         0.5 * (b.squares_y - 2) * b.square_mm, 0);
}

bool CameraSeesBoard(const Camera& cam, const ChessboardSpec& b, const Rigid3d& world_from_board,
                     double max_oblique_deg) {
  const Rigid3d cb = cam.cam_from_world * world_from_board;
  const Eigen::Vector3d n = cb.RotationMatrix().col(2);
  const Eigen::Vector3d c = cb * BoardCentreInBoard(b);
  if (c.z() <= 0) return false;
  if (-n.dot(c.normalized()) < std::cos(max_oblique_deg * kDeg)) return false;
  // The outline of squares + half the margin, 9 points a side.
  const double s = b.square_mm, m = 0.5 * b.margin_mm;
  const double x0 = -s - m, y0 = -s - m;
  const double x1 = (b.squares_x - 1) * s + m, y1 = (b.squares_y - 1) * s + m;
  for (int k = 0; k <= 8; ++k) {
    const double f = k / 8.0;
    for (const Eigen::Vector3d& q :
         {Eigen::Vector3d(x0 + f * (x1 - x0), y0, 0), Eigen::Vector3d(x0 + f * (x1 - x0), y1, 0),
          Eigen::Vector3d(x0, y0 + f * (y1 - y0), 0), Eigen::Vector3d(x1, y0 + f * (y1 - y0), 0)}) {
      const Eigen::Vector3d pc = cb * q;
      if (pc.z() <= 0) return false;
      const Eigen::Vector2d uv = cam.ImgFromCam(pc);
      if (uv.x() < 2 || uv.y() < 2 || uv.x() > cam.width - 3 || uv.y() > cam.height - 3) {
        return false;
      }
    }
  }
  return true;
}

Eigen::Quaterniond RandomBoardTilt(std::mt19937_64& rng, double min_deg, double max_deg) {
  std::uniform_real_distribution<double> u(0, 1);
  const double az = 2 * M_PI * u(rng), t = (min_deg + (max_deg - min_deg) * u(rng)) * kDeg;
  return Eigen::Quaterniond(Eigen::AngleAxisd(t, Eigen::Vector3d(std::cos(az), std::sin(az), 0)));
}

Rigid3d WorldFromReferenceBoard(const ChessboardSpec& board) {
  return Rigid3d(Eigen::Quaterniond::Identity(), -BoardCentreInBoard(board));
}

std::vector<PlannedBoardView> PlanBoardViews(const Rig& rig, const ChessboardSpec& board,
                                             const BoardViewDesign& d, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d centre = BoardCentreInBoard(board);
  auto seen_by = [&](const Rigid3d& p) {
    std::vector<int> cams;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      if (CameraSeesBoard(rig.cameras[c], board, p, d.max_oblique_deg))
        cams.push_back(static_cast<int>(c));
    }
    return cams;
  };
  std::vector<PlannedBoardView> out;
  const Rigid3d reference = WorldFromReferenceBoard(board);
  out.push_back({0, reference, seen_by(reference)});
  for (int k = 1, tries = 0; k < d.n_shared && tries < 100 * d.n_shared; ++tries) {
    const Eigen::Vector3d s = DrawVector3(u, rng);
    const Eigen::Vector3d at((2 * s.x() - 1) * d.shared_lateral_mm,
                             (2 * s.y() - 1) * d.shared_lateral_mm,
                             d.shared_z_min_mm + (d.shared_z_max_mm - d.shared_z_min_mm) * s.z());
    const Eigen::Quaterniond R =
        RandomBoardTilt(rng, 0, d.shared_tilt_deg) *
        Eigen::Quaterniond(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
    const Rigid3d pose(R, at - R * centre);
    std::vector<int> cams = seen_by(pose);
    if (cams.size() < 2) continue;
    out.push_back({k++, pose, cams});
  }
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& cam = rig.cameras[c];
    const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
    const double fx = cam.CalibrationMatrix()(0, 0);
    for (int k = 0, tries = 0; k < d.n_close && tries < 200 * d.n_close; ++tries) {
      const double z = d.close_min_mm + (d.close_max_mm - d.close_min_mm) * u(rng);
      const Eigen::Vector2d s = DrawVector2(u, rng);
      const Eigen::Vector3d at((s.x() - 0.5) * cam.width * z / fx,
                               (s.y() - 0.5) * cam.height * z / fx, z);
      // Board +z towards the camera: flip about x, turn, then tilt.
      const Eigen::Quaterniond R =
          RandomBoardTilt(rng, d.close_tilt_min_deg, d.close_tilt_max_deg) *
          Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())) *
          Eigen::Quaterniond(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
      const Rigid3d pose = world_from_cam * Rigid3d(R, at - R * centre);
      if (!CameraSeesBoard(cam, board, pose, d.max_oblique_deg)) continue;
      out.push_back({1000 * static_cast<int>(c + 1) + k++, pose, {static_cast<int>(c)}});
    }
  }
  return out;
}

std::vector<PlannedBoardView> InterleaveBoardViews(const std::vector<PlannedBoardView>& plan,
                                                   size_t num_cameras) {
  std::vector<PlannedBoardView> shared;
  std::vector<std::vector<PlannedBoardView>> close(num_cameras);
  size_t n_close = 0;
  for (const PlannedBoardView& v : plan) {
    if (v.frame < 1000) {
      shared.push_back(v);
      continue;
    }
    const size_t c = static_cast<size_t>(v.frame / 1000 - 1);
    if (c >= num_cameras) continue;
    close[c].push_back(v);
    n_close = std::max(n_close, close[c].size());
  }
  std::vector<PlannedBoardView> out;
  size_t s = 0, k = 0;
  while (s < shared.size() || k < n_close) {
    if (s < shared.size()) out.push_back(shared[s++]);
    for (int extra = 0; extra < 4 && s < shared.size() && s % 5 != 0; ++extra)
      out.push_back(shared[s++]);
    for (auto& c : close)
      if (k < c.size()) out.push_back(c[k]);
    ++k;
  }
  return out;
}

}  // namespace ocelli
