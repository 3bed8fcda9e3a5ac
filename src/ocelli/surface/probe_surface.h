// The sliding-sphere probe (the papers' reverse engineering: "the spherical target moves
// on the part like a probe"): the tracked centres of a sphere of radius R slid over a part
// lie on the part's surface offset by R. This turns them into the part itself: the
// centres' surface is meshed (mesh_from_points.h), each vertex gets the surface normal
// from its neighbourhood (principal axes of the centres around it), the normals are
// oriented one way across the mesh (propagated over its edges, then turned towards the
// side the probe was on), and every vertex moves by R against its normal.
//
// Where the part bends concave more sharply than the probe (an inside corner, a fillet
// smaller than R), the ball never touched it: the centres' surface has a concave crease
// there, and offsetting it would put points where the part is not. Those vertices are
// flagged (their concave curvature is above 1 / R), kept out of the deviation figures and
// coloured apart in the PLY, rather than silently folded into the mesh.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "ocelli/surface/mesh_from_points.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct ProbeSurfaceOptions {
  double probe_radius_mm = 0;                             // the sphere's radius, > 0
  Eigen::Vector3d probe_side = Eigen::Vector3d::UnitZ();  // from the part towards the probe
  // The centres are thinned to one (their mean) per cube of this size before meshing:
  // a probe samples densely along its strokes and sparsely across them. 0: all.
  double spacing_mm = 1.5;
  // Normals and curvature from the centres within this distance (0: 4 x spacing_mm).
  double neighbourhood_mm = 0;
  SurfaceOptions mesh;
  std::string Validate() const;
};

struct ProbeSurface {
  TriangleMesh centres;                  // the mesh of the (thinned) centres
  TriangleMesh part;                     // the same faces, vertices offset by R to the part
  std::vector<Eigen::Vector3d> normals;  // per vertex, unit, towards the probe
  std::vector<bool> flagged;             // per vertex: the ball could not reach the part here
  std::vector<bool> flagged_faces;       // per face: a flagged vertex, or bridging a crease
  int flagged_vertices = 0;
  // Faces of the centres' mesh dropped because an edge was more than 4 times the median
  // longest edge: the mesher bridging across the open patch, not a measured surface.
  int bridging_faces_removed = 0;
};

Result<ProbeSurface> PartFromProbeCentres(const std::vector<Eigen::Vector3d>& centres,
                                          const ProbeSurfaceOptions& options);

// The mesh against the true part: the distance from the part's surface of every vertex
// and every face centre (a face spanning a curve lies off it between its vertices).
struct MeshDeviation {
  double rms_mm = 0, max_mm = 0;          // vertices and faces that are not flagged
  double rms_all_mm = 0, max_all_mm = 0;  // everything
  int samples = 0, flagged_samples = 0;
  std::vector<double> vertex_mm;  // per vertex
};
MeshDeviation DeviationFromPart(const ProbeSurface& surface,
                                const std::function<double(const Eigen::Vector3d&)>& distance_mm);

// PLY (ASCII) with a colour per vertex: its deviation from blue (0) through green and
// yellow to red (scale_mm and above); flagged vertices magenta. Written atomically.
Status WriteDeviationPly(const ProbeSurface& surface, const MeshDeviation& deviation,
                         double scale_mm, const std::string& path);

}  // namespace ocelli
