// Probe points to a mesh, against surfaces whose area and volume are known exactly: a
// sphere sampled evenly (Fibonacci) with probe-like noise, an open cap of it, and the
// failures a user can cause (a flat or tiny point set, a bad file).
#include "ocelli/surface/mesh_from_points.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

namespace ocelli {
namespace {

std::vector<Eigen::Vector3d> SpherePoints(int n, double r, double noise, bool cap_only,
                                          uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, noise);
  std::vector<Eigen::Vector3d> pts;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, rho = std::sqrt(1 - z * z), phi = golden * i;
    if (cap_only && z < 0.3) continue;
    const Eigen::Vector3d dir(rho * std::cos(phi), rho * std::sin(phi), z);
    pts.push_back(Eigen::Vector3d(10, -20, 300) + (r + g(rng)) * dir);
  }
  return pts;
}

TEST(Surface, SphereFromProbePointsIsClosedWithItsAreaAndVolume) {
  const double r = 50;
  const std::vector<Eigen::Vector3d> pts = SpherePoints(800, r, 0.02, false, 3);
  Result<TriangleMesh> mesh = MeshFromPoints(pts);
  ASSERT_TRUE(mesh.ok()) << mesh.status().message();
  const MeshStats s = ComputeMeshStats(*mesh);
  std::printf(
      "sphere: %d vertices, %d faces, boundary %d, non-manifold %d, area %.1f (%.1f), volume "
      "%.0f (%.0f)\n",
      s.vertices, s.faces, s.boundary_edges, s.non_manifold_edges, s.area_mm2, 4 * M_PI * r * r,
      s.volume_mm3, 4.0 / 3 * M_PI * r * r * r);
  EXPECT_EQ(s.vertices, 800);  // every measured point is a vertex
  EXPECT_TRUE(s.closed);
  EXPECT_EQ(s.euler_characteristic, 2);  // one closed surface without handles
  // An inscribed polyhedron with ~6 mm edges on r = 50 mm: area and volume a little short.
  EXPECT_NEAR(s.area_mm2, 4 * M_PI * r * r, 0.02 * 4 * M_PI * r * r);
  EXPECT_NEAR(s.volume_mm3, 4.0 / 3 * M_PI * r * r * r, 0.03 * 4.0 / 3 * M_PI * r * r * r);
  // Every face lies on the sphere: its centroid within the chord sag of the surface.
  for (const auto& f : mesh->faces) {
    const Eigen::Vector3d c =
        (mesh->vertices[f[0]] + mesh->vertices[f[1]] + mesh->vertices[f[2]]) / 3;
    EXPECT_NEAR((c - Eigen::Vector3d(10, -20, 300)).norm(), r, 0.5);
  }
}

TEST(Surface, OpenCapHasARimAndNoFoldsAndItsFilesRoundTrip) {
  const std::vector<Eigen::Vector3d> pts = SpherePoints(1200, 40, 0.02, true, 4);
  Result<TriangleMesh> mesh = MeshFromPoints(pts);
  ASSERT_TRUE(mesh.ok()) << mesh.status().message();
  const MeshStats s = ComputeMeshStats(*mesh);
  EXPECT_FALSE(s.closed);
  EXPECT_GT(s.boundary_edges, 20);  // the cap's rim
  EXPECT_EQ(s.non_manifold_edges, 0);
  // Cap area 2 pi r h, h = r (1 - 0.3).
  const double area = 2 * M_PI * 40 * 40 * 0.7;
  EXPECT_NEAR(s.area_mm2, area, 0.05 * area);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ocelli_surface_test";
  std::filesystem::create_directories(dir);
  for (const char* ext : {".ply", ".stl", ".off", ".obj"}) {
    const std::string path = (dir / (std::string("cap") + ext)).string();
    ASSERT_TRUE(WriteMesh(*mesh, path).ok()) << path;
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
    EXPECT_GT(std::filesystem::file_size(path), 1000u);
  }
  // The PLY header states the counts.
  std::ifstream ply((dir / "cap.ply").string());
  std::string text((std::istreambuf_iterator<char>(ply)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("element vertex " + std::to_string(s.vertices)), std::string::npos);
  EXPECT_NE(text.find("element face " + std::to_string(s.faces)), std::string::npos);
  EXPECT_EQ(WriteMesh(*mesh, (dir / "cap.xyz").string()).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(WriteMesh(*mesh, "/nonexistent-dir/cap.ply").code(), StatusCode::kIoError);
}

TEST(Surface, FlatOrTooFewPointsAndBadFilesAreClearErrors) {
  std::vector<Eigen::Vector3d> flat;
  for (int i = 0; i < 10; ++i) {
    for (int j = 0; j < 10; ++j) flat.emplace_back(i, j, 5);
  }
  EXPECT_EQ(MeshFromPoints(flat).status().code(), StatusCode::kDegenerate);
  EXPECT_EQ(MeshFromPoints({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}}).status().code(),
            StatusCode::kDegenerate);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "ocelli_surface_test";
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "pts.csv").string(), bad = (dir / "bad.csv").string();
  std::ofstream(good) << "frame,marker_id,x_mm,y_mm,z_mm\n0,1,1.5,2,3\n1,1,4,5,6\n";
  std::ofstream(bad) << "x,y,z\n1,2,3\n1,two,3\n";
  Result<std::vector<Eigen::Vector3d>> p = ReadPointsCsv(good);
  ASSERT_TRUE(p.ok()) << p.status().message();
  ASSERT_EQ(p->size(), 2u);
  EXPECT_EQ((*p)[0], Eigen::Vector3d(1.5, 2, 3));
  Result<std::vector<Eigen::Vector3d>> q = ReadPointsCsv(bad);
  ASSERT_FALSE(q.ok());
  EXPECT_NE(q.status().message().find("bad.csv:3"), std::string::npos) << q.status().message();
}

}  // namespace
}  // namespace ocelli
