// The papers' reverse-engineering application, its last step: the surface points a
// touch probe measured (mm, in the rig's world frame) to a triangle mesh. The mesh is
// CGAL's advancing-front surface reconstruction (Cohen-Steiner & Da, "A greedy Delaunay-
// based surface reconstruction algorithm", 2004): it interpolates the points themselves
// (every vertex is a measured point, nothing is smoothed away), needs no normals, which
// a probe does not give, and copes with the sparse, uneven sampling of points touched by
// hand. Its two parameters are CGAL's: a candidate triangle is refused when its
// circumradius exceeds radius_ratio_bound times the local point spacing, and the
// front prefers triangles bending by less than beta.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct SurfaceOptions {
  double radius_ratio_bound = 5.0;  // CGAL's default
  double beta = 0.52;               // radians (30 degrees), CGAL's default
  std::string Validate() const;
};

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;  // mm
  std::vector<std::array<int, 3>> faces;  // indices into vertices
};

struct MeshStats {
  int vertices = 0, faces = 0, edges = 0;
  int boundary_edges = 0;        // edges of one face: holes, the rim of an open surface
  int non_manifold_edges = 0;    // edges of more than two faces
  bool closed = false;           // no boundary, no non-manifold edge
  int euler_characteristic = 0;  // V - E + F: 2 for a closed surface without handles
  double area_mm2 = 0;
  double volume_mm3 = 0;  // enclosed, for a closed mesh (else 0)
};

// Errors: InvalidArgument (bad options, non-finite points), Degenerate (fewer than 4
// distinct points, or all on a plane or a line: no surface to find).
Result<TriangleMesh> MeshFromPoints(const std::vector<Eigen::Vector3d>& points,
                                    const SurfaceOptions& options = {});

MeshStats ComputeMeshStats(const TriangleMesh& mesh);

// By extension: .ply (ASCII), .stl (ASCII), .off, .obj. Written to a temporary file and
// renamed, so a full disk never leaves half a mesh under the name; errors name the file.
Status WriteMesh(const TriangleMesh& mesh, const std::string& path);

// Points from a CSV with a header naming x, y, z columns (x_mm, y_mm, z_mm also do;
// other columns are ignored, e.g. tracks.csv of a probe run). Errors name file:line.
Result<std::vector<Eigen::Vector3d>> ReadPointsCsv(const std::string& path);

}  // namespace ocelli
