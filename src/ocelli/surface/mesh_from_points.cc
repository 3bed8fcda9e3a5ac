#include "ocelli/surface/mesh_from_points.h"

#include <CGAL/Advancing_front_surface_reconstruction.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "ocelli/util/atomic_file.h"
#include "ocelli/util/string_util.h"

namespace ocelli {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::string SurfaceOptions::Validate() const {
  if (!(radius_ratio_bound > 0) || !std::isfinite(radius_ratio_bound))
    return "radius_ratio_bound must be > 0";
  if (!(beta > 0) || !(beta < M_PI)) return "beta must be in (0, pi)";
  return "";
}

Result<TriangleMesh> MeshFromPoints(const std::vector<Eigen::Vector3d>& points,
                                    const SurfaceOptions& options) {
  if (std::string e = options.Validate(); !e.empty())
    return Status::InvalidArgument("surface: " + e);
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      return Status::InvalidArgument("surface: point " + std::to_string(i) + " is not finite");
  }
  // Distinct points and their extent: fewer than 4, or all on a plane, span no volume,
  // and the 3-D Delaunay triangulation the method grows its front in does not exist.
  std::vector<Eigen::Vector3d> unique = points;
  std::sort(unique.begin(), unique.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
  if (unique.size() < 4) {
    return Status::Degenerate("surface: " + std::to_string(unique.size()) +
                              " distinct points; at least 4 needed");
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : unique) mean += p;
  mean /= static_cast<double>(unique.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : unique) cov += (p - mean) * (p - mean).transpose();
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
  if (ev(0) <= 1e-12 * ev(2)) {
    return Status::Degenerate(
        "surface: the points lie on a plane or a line: no surface to enclose");
  }
  std::vector<Kernel::Point_3> pts;
  pts.reserve(unique.size());
  for (const auto& p : unique) pts.emplace_back(p.x(), p.y(), p.z());
  std::vector<std::array<std::size_t, 3>> facets;
  CGAL::advancing_front_surface_reconstruction(pts.begin(), pts.end(), std::back_inserter(facets),
                                               options.radius_ratio_bound, options.beta);
  if (facets.empty()) return Status::Degenerate("surface: no triangle found for these points");
  TriangleMesh mesh;
  mesh.vertices = std::move(unique);
  mesh.faces.reserve(facets.size());
  for (const auto& f : facets) {
    mesh.faces.push_back({static_cast<int>(f[0]), static_cast<int>(f[1]), static_cast<int>(f[2])});
  }
  return mesh;
}

MeshStats ComputeMeshStats(const TriangleMesh& mesh) {
  MeshStats s;
  s.vertices = static_cast<int>(mesh.vertices.size());
  s.faces = static_cast<int>(mesh.faces.size());
  std::map<std::pair<int, int>, int> edges;
  double signed_volume = 0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d& b = mesh.vertices[f[1]];
    const Eigen::Vector3d& c = mesh.vertices[f[2]];
    s.area_mm2 += 0.5 * (b - a).cross(c - a).norm();
    signed_volume += a.dot(b.cross(c)) / 6.0;  // divergence theorem, oriented faces
    for (int k = 0; k < 3; ++k) {
      const int u = f[k], v = f[(k + 1) % 3];
      ++edges[{std::min(u, v), std::max(u, v)}];
    }
  }
  s.edges = static_cast<int>(edges.size());
  for (const auto& [e, n] : edges) {
    if (n == 1) ++s.boundary_edges;
    if (n > 2) ++s.non_manifold_edges;
  }
  s.closed = s.faces > 0 && s.boundary_edges == 0 && s.non_manifold_edges == 0;
  s.euler_characteristic = s.vertices - s.edges + s.faces;
  s.volume_mm3 = s.closed ? std::abs(signed_volume) : 0.0;
  return s;
}

Status WriteMesh(const TriangleMesh& mesh, const std::string& path) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext != ".ply" && ext != ".stl" && ext != ".off" && ext != ".obj") {
    return Status::InvalidArgument(path + ": unknown mesh format (use .ply, .stl, .off or .obj)");
  }
  return WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return Status::IoError(path + ": cannot write (" + tmp + ")");
    char line[160];
    auto vertex = [&](const Eigen::Vector3d& v) {
      std::snprintf(line, sizeof(line), "%.6f %.6f %.6f", v.x(), v.y(), v.z());
      return std::string(line);
    };
    if (ext == ".ply") {
      out << "ply\nformat ascii 1.0\ncomment ocelli surface mesh, mm\nelement vertex "
          << mesh.vertices.size() << "\nproperty double x\nproperty double y\nproperty double z\n"
          << "element face " << mesh.faces.size()
          << "\nproperty list uchar int vertex_indices\nend_header\n";
      for (const auto& v : mesh.vertices) out << vertex(v) << "\n";
      for (const auto& f : mesh.faces) out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    } else if (ext == ".off") {
      out << "OFF\n" << mesh.vertices.size() << " " << mesh.faces.size() << " 0\n";
      for (const auto& v : mesh.vertices) out << vertex(v) << "\n";
      for (const auto& f : mesh.faces) out << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    } else if (ext == ".obj") {
      out << "# ocelli surface mesh, mm\n";
      for (const auto& v : mesh.vertices) out << "v " << vertex(v) << "\n";
      for (const auto& f : mesh.faces)
        out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
    } else {
      out << "solid ocelli\n";
      for (const auto& f : mesh.faces) {
        const Eigen::Vector3d& a = mesh.vertices[f[0]];
        const Eigen::Vector3d& b = mesh.vertices[f[1]];
        const Eigen::Vector3d& c = mesh.vertices[f[2]];
        const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
        out << " facet normal " << vertex(n.allFinite() ? n : Eigen::Vector3d::Zero())
            << "\n  outer loop\n"
            << "   vertex " << vertex(a) << "\n   vertex " << vertex(b) << "\n   vertex "
            << vertex(c) << "\n  endloop\n endfacet\n";
      }
      out << "endsolid ocelli\n";
    }
    out.flush();
    if (!out) return Status::IoError(path + ": write failed (disk full?)");
    return Status::Ok();
  });
}

Result<std::vector<Eigen::Vector3d>> ReadPointsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open");
  std::string line;
  if (!std::getline(in, line))
    return Status::InvalidArgument(path + ":1: empty file (want a header x,y,z)");
  const std::vector<std::string> header = Split(Trim(line), ',');
  int col[3] = {-1, -1, -1};
  for (size_t i = 0; i < header.size(); ++i) {
    const std::string h = Lower(std::string(Trim(header[i])));
    for (int k = 0; k < 3; ++k) {
      const std::string name(1, "xyz"[k]);
      if (h == name || h == name + "_mm") col[k] = static_cast<int>(i);
    }
  }
  if (col[0] < 0 || col[1] < 0 || col[2] < 0) {
    return Status::InvalidArgument(path +
                                   ":1: the header needs x, y, z (or x_mm, y_mm, z_mm) columns");
  }
  std::vector<Eigen::Vector3d> points;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (Trim(line).empty()) continue;
    const std::vector<std::string> f = Split(Trim(line), ',');
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) {
      if (col[k] >= static_cast<int>(f.size())) {
        return Status::InvalidArgument(path + ":" + std::to_string(line_no) + ": too few columns");
      }
      try {
        size_t used = 0;
        const std::string v(Trim(f[col[k]]));
        p(k) = std::stod(v, &used);
        if (used != v.size() || !std::isfinite(p(k))) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        return Status::InvalidArgument(path + ":" + std::to_string(line_no) + ": '" + f[col[k]] +
                                       "' is not a number");
      }
    }
    points.push_back(p);
  }
  return points;
}

}  // namespace ocelli
