#include "ocelli/surface/probe_surface.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <deque>
#include <sstream>
#include <unordered_map>

#include "ocelli/util/atomic_file.h"

namespace ocelli {
namespace {

struct CellKey {
  int64_t x, y, z;
  bool operator==(const CellKey&) const = default;
};
struct CellHash {
  size_t operator()(const CellKey& k) const {
    return static_cast<size_t>(k.x * 73856093) ^ static_cast<size_t>(k.y * 19349663) ^
           static_cast<size_t>(k.z * 83492791);
  }
};
CellKey KeyOf(const Eigen::Vector3d& p, double cell) {
  return {static_cast<int64_t>(std::floor(p.x() / cell)),
          static_cast<int64_t>(std::floor(p.y() / cell)),
          static_cast<int64_t>(std::floor(p.z() / cell))};
}

// A uniform grid of points for the neighbours within `radius` of a point.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double radius)
      : points_(points), cell_(radius) {
    for (size_t i = 0; i < points.size(); ++i) cells_[KeyOf(points[i], cell_)].push_back(i);
  }
  void Near(const Eigen::Vector3d& p, double radius, std::vector<size_t>* out) const {
    out->clear();
    const CellKey k = KeyOf(p, cell_);
    for (int64_t dx = -1; dx <= 1; ++dx)
      for (int64_t dy = -1; dy <= 1; ++dy)
        for (int64_t dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find({k.x + dx, k.y + dy, k.z + dz});
          if (it == cells_.end()) continue;
          for (size_t j : it->second)
            if ((points_[j] - p).squaredNorm() <= radius * radius) out->push_back(j);
        }
  }

 private:
  const std::vector<Eigen::Vector3d>& points_;
  double cell_;
  std::unordered_map<CellKey, std::vector<size_t>, CellHash> cells_;
};

}  // namespace

std::string ProbeSurfaceOptions::Validate() const {
  if (!(probe_radius_mm > 0) || !std::isfinite(probe_radius_mm))
    return "probe radius must be > 0 mm";
  if (!probe_side.allFinite() || !(probe_side.norm() > 0)) return "probe side must be a direction";
  if (!(spacing_mm >= 0) || !std::isfinite(spacing_mm)) return "spacing must be >= 0 mm";
  if (!(neighbourhood_mm >= 0) || !std::isfinite(neighbourhood_mm))
    return "neighbourhood must be >= 0 mm";
  if (spacing_mm == 0 && neighbourhood_mm == 0)
    return "with spacing 0 the neighbourhood must be given";
  return mesh.Validate();
}

Result<ProbeSurface> PartFromProbeCentres(const std::vector<Eigen::Vector3d>& centres,
                                          const ProbeSurfaceOptions& o) {
  if (std::string e = o.Validate(); !e.empty()) return Status::InvalidArgument(e);
  std::vector<Eigen::Vector3d> points;
  if (o.spacing_mm > 0) {
    std::unordered_map<CellKey, std::pair<Eigen::Vector3d, int>, CellHash> cells;
    for (const Eigen::Vector3d& c : centres) {
      auto& [sum, n] = cells[KeyOf(c, o.spacing_mm)];
      if (n == 0) sum.setZero();
      sum += c;
      ++n;
    }
    for (const auto& [key, sn] : cells) points.push_back(sn.first / sn.second);
  } else {
    points = centres;
  }
  Result<TriangleMesh> mesh = MeshFromPoints(points, o.mesh);
  if (!mesh.ok()) return mesh.status();
  ProbeSurface out;
  out.centres = *mesh;
  // Faces that bridge across the sampled patch (the advancing front closing an open,
  // curved sheet into a tube): an edge far longer than the mesh's typical one is no
  // measured surface. They go.
  {
    std::vector<double> edges;
    auto longest = [&](const std::array<int, 3>& f) {
      const auto& p = out.centres.vertices;
      return std::max(
          {(p[f[0]] - p[f[1]]).norm(), (p[f[1]] - p[f[2]]).norm(), (p[f[2]] - p[f[0]]).norm()});
    };
    for (const auto& f : out.centres.faces) edges.push_back(longest(f));
    std::vector<double> sorted = edges;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double limit = 4 * sorted[sorted.size() / 2];
    std::vector<std::array<int, 3>> kept;
    for (size_t i = 0; i < edges.size(); ++i) {
      if (edges[i] <= limit) {
        kept.push_back(out.centres.faces[i]);
      } else {
        ++out.bridging_faces_removed;
      }
    }
    out.centres.faces = std::move(kept);
  }
  const std::vector<Eigen::Vector3d>& v = out.centres.vertices;
  const size_t n = v.size();
  const double radius = o.neighbourhood_mm > 0 ? o.neighbourhood_mm : 4 * o.spacing_mm;
  PointGrid grid(v, radius);

  // Normals: the direction of least spread of the neighbourhood. Where the neighbourhood
  // is nearly a line (a patch's corner, the end of a lone stroke) that direction is not
  // defined: the neighbourhood grows (twice, four times) until it spans a surface.
  out.normals.assign(n, Eigen::Vector3d::UnitZ());
  PointGrid wide(v, 4 * radius);
  std::vector<size_t> near;
  for (size_t i = 0; i < n; ++i) {
    for (double scale : {1.0, 2.0, 4.0}) {
      (scale == 1.0 ? grid : wide).Near(v[i], scale * radius, &near);
      if (near.size() < 3) continue;
      // Nearer centres weigh more (Gaussian, sd half the radius): where the surface
      // bends unevenly across the neighbourhood (an edge's round meeting a flat) the far
      // side would tilt the plane.
      const double sigma2 = 0.25 * scale * scale * radius * radius;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      double wsum = 0;
      for (size_t j : near) {
        const double w = std::exp(-0.5 * (v[j] - v[i]).squaredNorm() / sigma2);
        mean += w * v[j];
        wsum += w;
      }
      mean /= wsum;
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (size_t j : near) {
        const double w = std::exp(-0.5 * (v[j] - v[i]).squaredNorm() / sigma2);
        cov += w * (v[j] - mean) * (v[j] - mean).transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      out.normals[i] = eig.eigenvectors().col(0).normalized();
      // Spread across the surface at least a tenth of the spread along it (in sd).
      if (eig.eigenvalues()(1) > 0.01 * eig.eigenvalues()(2)) break;
    }
  }
  // One orientation across the surface. Where a normal clearly faces the probe side or
  // away from it, it is turned towards the probe; where it is nearly perpendicular to
  // that side (a wall the probe slid down) the orientation comes over the mesh's edges
  // from the vertices already decided, each turned to agree with the one it was reached
  // from.
  std::vector<std::vector<int>> adjacent(n);
  for (const auto& f : out.centres.faces) {
    for (int k = 0; k < 3; ++k) {
      adjacent[f[k]].push_back(f[(k + 1) % 3]);
      adjacent[f[k]].push_back(f[(k + 2) % 3]);
    }
  }
  const Eigen::Vector3d side = o.probe_side.normalized();
  std::vector<bool> done(n, false);
  std::deque<size_t> queue;
  for (size_t i = 0; i < n; ++i) {
    const double c = out.normals[i].dot(side);
    if (std::abs(c) < 0.25) continue;
    if (c < 0) out.normals[i] = -out.normals[i];
    done[i] = true;
    queue.push_back(i);
  }
  if (queue.empty() && n > 0) {  // all perpendicular: a wall alone, any start will do
    done[0] = true;
    queue.push_back(0);
  }
  while (!queue.empty()) {
    const size_t i = queue.front();
    queue.pop_front();
    for (int j : adjacent[i]) {
      if (done[j]) continue;
      if (out.normals[j].dot(out.normals[i]) < 0) out.normals[j] = -out.normals[j];
      done[j] = true;
      queue.push_back(j);
    }
  }
  // Offset, and the flag: the largest normal curvature towards the probe in the
  // neighbourhood (2 (d . n) / |d|^2 of each neighbour d, the neighbours too close to tell
  // bend from noise left out), above 1 / R where the centres bend concave more sharply
  // than the ball.
  const double r = o.probe_radius_mm;
  out.part = out.centres;
  out.flagged.assign(n, false);
  for (size_t i = 0; i < n; ++i) {
    out.part.vertices[i] = v[i] - r * out.normals[i];
    grid.Near(v[i], radius, &near);
    double k = -1;
    for (size_t j : near) {
      const Eigen::Vector3d d = v[j] - v[i];
      const double d2 = d.squaredNorm();
      if (d2 < 0.25 * radius * radius) continue;  // too close: noise, not bend
      k = std::max(k, 2 * d.dot(out.normals[i]) / d2);
    }
    if (k > 1.0 / r) {
      out.flagged[i] = true;
      ++out.flagged_vertices;
    }
  }
  // A face is flagged with its vertices, and also where it bridges a concave crease
  // itself (its vertices unflagged, far apart on both sides): its centre rises towards
  // the probe over a vertex's tangent plane by more than a bend of radius R allows.
  out.flagged_faces.assign(out.centres.faces.size(), false);
  for (size_t fi = 0; fi < out.centres.faces.size(); ++fi) {
    const auto& f = out.centres.faces[fi];
    const Eigen::Vector3d c = (v[f[0]] + v[f[1]] + v[f[2]]) / 3.0;
    bool flag = out.flagged[f[0]] || out.flagged[f[1]] || out.flagged[f[2]];
    for (int k = 0; k < 3 && !flag; ++k) {
      const Eigen::Vector3d d = c - v[f[k]];
      if (d.squaredNorm() > 0 && 2 * d.dot(out.normals[f[k]]) / d.squaredNorm() > 1.0 / r)
        flag = true;
    }
    out.flagged_faces[fi] = flag;
  }
  return out;
}

MeshDeviation DeviationFromPart(const ProbeSurface& s,
                                const std::function<double(const Eigen::Vector3d&)>& distance_mm) {
  MeshDeviation d;
  double sum2 = 0, sum2_all = 0;
  int n = 0, n_all = 0;
  auto add = [&](double e, bool flagged) {
    sum2_all += e * e;
    ++n_all;
    d.max_all_mm = std::max(d.max_all_mm, e);
    if (flagged) {
      ++d.flagged_samples;
      return;
    }
    sum2 += e * e;
    ++n;
    d.max_mm = std::max(d.max_mm, e);
  };
  for (size_t i = 0; i < s.part.vertices.size(); ++i) {
    d.vertex_mm.push_back(distance_mm(s.part.vertices[i]));
    add(d.vertex_mm.back(), s.flagged[i]);
  }
  for (size_t i = 0; i < s.part.faces.size(); ++i) {
    const auto& f = s.part.faces[i];
    const Eigen::Vector3d c =
        (s.part.vertices[f[0]] + s.part.vertices[f[1]] + s.part.vertices[f[2]]) / 3.0;
    add(distance_mm(c), s.flagged_faces[i]);
  }
  d.samples = n_all;
  d.rms_mm = n ? std::sqrt(sum2 / n) : 0;
  d.rms_all_mm = n_all ? std::sqrt(sum2_all / n_all) : 0;
  return d;
}

Status WriteDeviationPly(const ProbeSurface& s, const MeshDeviation& d, double scale_mm,
                         const std::string& path) {
  std::ostringstream out;
  out << "ply\nformat ascii 1.0\ncomment ocelli probe surface, mm, coloured by deviation "
         "(blue 0 to red "
      << scale_mm << " mm; magenta: flagged)\nelement vertex " << s.part.vertices.size()
      << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\n"
         "property uchar green\nproperty uchar blue\nelement face "
      << s.part.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  out.precision(10);
  for (size_t i = 0; i < s.part.vertices.size(); ++i) {
    const Eigen::Vector3d& p = s.part.vertices[i];
    int rgb[3] = {255, 0, 255};
    if (!s.flagged[i]) {
      // Blue -> cyan -> green -> yellow -> red.
      const double t =
          std::clamp(i < d.vertex_mm.size() ? d.vertex_mm[i] / scale_mm : 0.0, 0.0, 1.0);
      const double h = 4 * t;
      const double r = std::clamp(h - 2, 0.0, 1.0), g = std::clamp(h < 2 ? h : 4 - h, 0.0, 1.0),
                   b = std::clamp(2 - h, 0.0, 1.0);
      rgb[0] = static_cast<int>(std::lround(255 * r));
      rgb[1] = static_cast<int>(std::lround(255 * g));
      rgb[2] = static_cast<int>(std::lround(255 * b));
    }
    out << p.x() << " " << p.y() << " " << p.z() << " " << rgb[0] << " " << rgb[1] << " " << rgb[2]
        << "\n";
  }
  for (const auto& f : s.part.faces) out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
  return WriteTextFileAtomically(path, out.str());
}

}  // namespace ocelli
