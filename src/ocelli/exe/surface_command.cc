// `ocelli surface mesh --in POINTS.csv --out MESH.ply|stl|off|obj [--json]`: the points a
// touch probe measured to a triangle mesh (surface/mesh_from_points.h), with what a user
// checks first: closed or not, holes, area, enclosed volume.
#include <iostream>
#include <nlohmann/json.hpp>

#include "ocelli/exe/command.h"
#include "ocelli/surface/mesh_from_points.h"

namespace ocelli {
namespace {

struct SurfaceFlags {
  std::string in, out;
  SurfaceOptions options;
  bool json = false;
};

std::function<int()> SetupSurface(CLI::App* app) {
  auto f = std::make_shared<SurfaceFlags>();
  CLI::App* mesh = app->add_subcommand(
      "mesh", "surface points (CSV with x, y, z columns, mm) to a triangle mesh");
  mesh->add_option("--in", f->in, "points CSV (a header naming x, y, z or x_mm, y_mm, z_mm)")
      ->required();
  mesh->add_option("--out", f->out, "mesh file: .ply, .stl, .off or .obj")->required();
  mesh->add_option("--radius-ratio", f->options.radius_ratio_bound,
                   "refuse triangles larger than this times the local spacing")
      ->capture_default_str();
  mesh->add_option("--beta", f->options.beta, "preferred largest bend between triangles, rad")
      ->capture_default_str();
  mesh->add_flag("--json", f->json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    Result<std::vector<Eigen::Vector3d>> points = ReadPointsCsv(f->in);
    if (!points.ok()) {
      std::cerr << "ocelli surface: " << points.status().message() << "\n";
      return kExitBadInput;
    }
    Result<TriangleMesh> m = MeshFromPoints(*points, f->options);
    if (!m.ok()) {
      std::cerr << "ocelli surface: " << f->in << ": " << m.status().message() << "\n";
      return m.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
    }
    if (Status s = WriteMesh(*m, f->out); !s.ok()) {
      std::cerr << "ocelli surface: " << s.message() << "\n";
      return s.code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
    }
    const MeshStats st = ComputeMeshStats(*m);
    nlohmann::json j = {{"in", f->in},
                        {"out", f->out},
                        {"points", points->size()},
                        {"vertices", st.vertices},
                        {"faces", st.faces},
                        {"closed", st.closed},
                        {"boundary_edges", st.boundary_edges},
                        {"non_manifold_edges", st.non_manifold_edges},
                        {"euler_characteristic", st.euler_characteristic},
                        {"area_mm2", st.area_mm2},
                        {"volume_mm3", st.volume_mm3}};
    if (f->json) {
      std::cout << j.dump() << "\n";
    } else {
      std::cout << "wrote " << f->out << ": " << st.vertices << " vertices, " << st.faces
                << " triangles, "
                << (st.closed ? "closed"
                              : "open (" + std::to_string(st.boundary_edges) + " boundary edges)")
                << ", area " << st.area_mm2 << " mm^2";
      if (st.closed) std::cout << ", volume " << st.volume_mm3 << " mm^3";
      std::cout << "\n";
    }
    return kExitOk;
  };
}

OCELLI_REGISTER_COMMAND("surface", "probe points to a triangle mesh (CGAL)", SetupSurface);

}  // namespace
}  // namespace ocelli
