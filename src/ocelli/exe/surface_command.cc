// `ocelli surface mesh --in POINTS.csv --out MESH.ply|stl|off|obj [--json]`: the points a
// touch probe measured to a triangle mesh (surface/mesh_from_points.h), with what a user
// checks first: closed or not, holes, area, enclosed volume. With --probe-radius R the
// points are the centres of a sphere slid over the part (surface/probe_surface.h) and the
// mesh is the part's; --part builtin:probe-NAME compares it with the simulator's part.
#include <iostream>
#include <nlohmann/json.hpp>

#include "ocelli/camera/rig.h"
#include "ocelli/exe/command.h"
#include "ocelli/sim/probe_parts.h"
#include "ocelli/surface/mesh_from_points.h"
#include "ocelli/surface/probe_surface.h"

namespace ocelli {
namespace {

struct SurfaceFlags {
  std::string in, out;
  SurfaceOptions options;
  bool json = false;
  double probe_radius_mm = 0;
  std::string probe_side = "+z";
  std::string rig;
  double spacing_mm = 1.5;
  std::string part;
  double colour_scale_mm = 0.5;
};

// "+z", "-x", ... or "X,Y,Z"; "cameras": from the point cloud towards the rig's cameras.
Result<Eigen::Vector3d> ProbeSide(const SurfaceFlags& f, const std::vector<Eigen::Vector3d>& p) {
  const std::string& s = f.probe_side;
  if (s.size() == 2 && (s[0] == '+' || s[0] == '-') && s[1] >= 'x' && s[1] <= 'z') {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[s[1] - 'x'] = s[0] == '+' ? 1 : -1;
    return d;
  }
  if (s == "cameras") {
    if (f.rig.empty()) return Status::InvalidArgument("--probe-side cameras needs --rig");
    Result<Rig> rig = ReadRig(f.rig);
    if (!rig.ok()) return rig.status();
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& x : p) centroid += x;
    centroid /= static_cast<double>(p.size());
    // The cameras saw the sphere, so they were on its side of the part.
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (const Camera& c : rig->cameras) d += (c.CenterInWorld() - centroid).normalized();
    if (!(d.norm() > 1e-6))
      return Status::InvalidArgument(
          "--probe-side cameras: the cameras surround the points; give the side");
    return d.normalized();
  }
  double x = 0, y = 0, z = 0;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) == 3) {
    const Eigen::Vector3d d(x, y, z);
    if (d.allFinite() && d.norm() > 0) return d.normalized();
  }
  return Status::InvalidArgument("--probe-side: '" + s +
                                 "' is none of +x, -x, +y, -y, +z, -z, X,Y,Z, cameras");
}

int ProbeMesh(const SurfaceFlags& f, const std::vector<Eigen::Vector3d>& points) {
  ProbePart part;
  if (!f.part.empty()) {
    Result<ProbePart> p = ProbePartByName(f.part);
    if (!p.ok()) {
      std::cerr << "ocelli surface: --part: " << p.status().message() << "\n";
      return kExitBadInput;
    }
    part = *p;
  }
  Result<Eigen::Vector3d> side = ProbeSide(f, points);
  if (!side.ok()) {
    std::cerr << "ocelli surface: " << side.status().message() << "\n";
    return kExitBadInput;
  }
  ProbeSurfaceOptions o;
  o.probe_radius_mm = f.probe_radius_mm;
  o.probe_side = *side;
  o.spacing_mm = f.spacing_mm;
  o.mesh = f.options;
  Result<ProbeSurface> s = PartFromProbeCentres(points, o);
  if (!s.ok()) {
    std::cerr << "ocelli surface: " << f.in << ": " << s.status().message() << "\n";
    return s.status().code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
  }
  nlohmann::json j = {{"in", f.in},
                      {"out", f.out},
                      {"points", points.size()},
                      {"probe_radius_mm", f.probe_radius_mm},
                      {"probe_side", {o.probe_side.x(), o.probe_side.y(), o.probe_side.z()}},
                      {"vertices", s->part.vertices.size()},
                      {"faces", s->part.faces.size()},
                      {"flagged_vertices", s->flagged_vertices},
                      {"bridging_faces_removed", s->bridging_faces_removed}};
  Status written;
  if (!f.part.empty()) {
    const MeshDeviation d =
        DeviationFromPart(*s, [&](const Eigen::Vector3d& p) { return part.DistanceMm(p); });
    j["part"] = part.name;
    j["deviation_rms_mm"] = d.rms_mm;
    j["deviation_max_mm"] = d.max_mm;
    j["deviation_rms_all_mm"] = d.rms_all_mm;
    j["deviation_max_all_mm"] = d.max_all_mm;
    j["deviation_samples"] = d.samples;
    j["flagged_samples"] = d.flagged_samples;
    const bool ply = f.out.size() > 4 && f.out.compare(f.out.size() - 4, 4, ".ply") == 0;
    written = ply ? WriteDeviationPly(*s, d, f.colour_scale_mm, f.out) : WriteMesh(s->part, f.out);
  } else {
    written = WriteMesh(s->part, f.out);
  }
  if (!written.ok()) {
    std::cerr << "ocelli surface: " << written.message() << "\n";
    return written.code() == StatusCode::kInvalidArgument ? kExitBadInput : kExitFailure;
  }
  if (f.json) {
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "wrote " << f.out << ": the part under " << points.size() << " probe centres, "
              << s->part.vertices.size() << " vertices, " << s->part.faces.size() << " triangles, "
              << s->flagged_vertices
              << " vertices flagged (the ball could not reach the part there)";
    if (!f.part.empty()) {
      std::cout << "; deviation from " << part.name << " RMS "
                << j["deviation_rms_mm"].get<double>() << " mm, max "
                << j["deviation_max_mm"].get<double>() << " mm";
    }
    std::cout << "\n";
  }
  return kExitOk;
}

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
  mesh->add_option("--probe-radius", f->probe_radius_mm,
                   "the points are centres of a sphere of this radius slid over the part, mm")
      ->check(FiniteIn(0, 1e4, true));
  mesh->add_option("--probe-side", f->probe_side,
                   "where the probe was: +x..-z, a direction X,Y,Z, or cameras (with --rig)")
      ->capture_default_str();
  mesh->add_option("--rig", f->rig, "the rig, for --probe-side cameras");
  mesh->add_option("--spacing", f->spacing_mm, "probe: centres thinned to one per this many mm")
      ->check(FiniteIn(0.01, 1e3))
      ->capture_default_str();
  mesh->add_option("--part", f->part,
                   "probe: compare with a simulated part (builtin:probe-plane, ...); a .ply is "
                   "then coloured by the deviation");
  mesh->add_option("--colour-scale", f->colour_scale_mm, "deviation shown red from here, mm")
      ->check(FiniteIn(0, 1e3, true))
      ->capture_default_str();
  mesh->add_flag("--json", f->json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    Result<std::vector<Eigen::Vector3d>> points = ReadPointsCsv(f->in);
    if (!points.ok()) {
      std::cerr << "ocelli surface: " << points.status().message() << "\n";
      return kExitBadInput;
    }
    if (f->probe_radius_mm > 0) return ProbeMesh(*f, *points);
    if (!f->part.empty()) {
      std::cerr << "ocelli surface: --part needs --probe-radius\n";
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
