#include "ocelli/surface/probe_surface.h"

#include <gtest/gtest.h>

#include <random>

#include "ocelli/sim/probe_parts.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// The centres a tracker reports while the probe scenario's sphere slides over the part:
// its path sampled at 30 frame sets/s, with the tracker's noise (0.006 mm RMS per axis,
// what `ocelli track` measures on these scenes).
std::vector<Eigen::Vector3d> TrackedCentres(const std::string& name, uint64_t seed) {
  Result<Scenario> s = BuiltinScenario(name);
  EXPECT_TRUE(s.ok());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 0.006);
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < s->NumFrames(); ++k) {
    const SimFrame f = s->Frame(k);
    for (const SphereInstance& sp : f.spheres)
      out.push_back(sp.center_in_world + DrawVector3(noise, rng));
  }
  return out;
}

// Ground truth: the part's analytic surface. Done-when of the probe: RMS deviation
// <= 0.1 mm and max <= 0.5 mm; only the step has a region the 20 mm ball cannot reach
// (the inside corner where the wall meets the floor), and it is flagged, nowhere else.
TEST(ProbeSurface, KnownPartsAreReconstructedWithinTheProbesAccuracy) {
  for (const std::string& name : ProbePartNames()) {
    for (uint64_t seed : {3, 11}) {
      SCOPED_TRACE(name + " seed " + std::to_string(seed));
      Result<ProbePart> part = ProbePartByName(name);
      ASSERT_TRUE(part.ok());
      ProbeSurfaceOptions o;
      o.probe_radius_mm = 10;
      Result<ProbeSurface> s = PartFromProbeCentres(TrackedCentres(name, seed), o);
      ASSERT_TRUE(s.ok()) << s.status().message();
      const MeshDeviation d =
          DeviationFromPart(*s, [&](const Eigen::Vector3d& p) { return part->DistanceMm(p); });
      std::printf(
          "%s: %zu vertices, %zu faces, %d flagged; deviation RMS %.4f mm, max %.4f mm "
          "(all: %.4f, %.4f)\n",
          name.c_str(), s->part.vertices.size(), s->part.faces.size(), s->flagged_vertices,
          d.rms_mm, d.max_mm, d.rms_all_mm, d.max_all_mm);
      EXPECT_GT(s->part.faces.size(), 500u);
      EXPECT_LE(d.rms_mm, 0.1);
      EXPECT_LE(d.max_mm, 0.5);
      if (part->kind == ProbePart::Kind::kStep) {
        EXPECT_GT(s->flagged_vertices, 0);
        // Flagged only around the inside corner: the centres' crease at x = -R, z = R.
        for (size_t i = 0; i < s->centres.vertices.size(); ++i) {
          if (!s->flagged[i]) continue;
          const Eigen::Vector3d& c = s->centres.vertices[i];
          EXPECT_LT(std::hypot(c.x() + 10, c.z() - 10), 8.0) << c.transpose();
        }
        // Unflagged, the step's offset mesh misses by more than the probe's accuracy only
        // at that corner: the flag is what keeps it out.
        EXPECT_GT(d.max_all_mm, d.max_mm);
      } else {
        EXPECT_EQ(s->flagged_vertices, 0);
      }
    }
  }
}

TEST(ProbeSurface, TheProbeSideDecidesWhichWayTheOffsetGoes) {
  // The plane's centres at z = 10: with the probe above, the part is at z = 0; told the
  // probe was below, the part would be at z = 20.
  const std::vector<Eigen::Vector3d> c = TrackedCentres("probe-plane", 5);
  ProbeSurfaceOptions o;
  o.probe_radius_mm = 10;
  o.probe_side = -Eigen::Vector3d::UnitZ();
  Result<ProbeSurface> s = PartFromProbeCentres(c, o);
  ASSERT_TRUE(s.ok());
  double mean_z = 0;
  for (const Eigen::Vector3d& p : s->part.vertices) mean_z += p.z();
  EXPECT_NEAR(mean_z / s->part.vertices.size(), 20.0, 0.01);
  o.probe_radius_mm = -1;
  EXPECT_FALSE(PartFromProbeCentres(c, o).ok());
}

}  // namespace
}  // namespace ocelli
