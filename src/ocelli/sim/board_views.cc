#include "ocelli/sim/board_views.h"

#include <cmath>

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

}  // namespace ocelli
