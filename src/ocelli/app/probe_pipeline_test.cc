// The sliding-sphere probe end to end: each probe scenario rendered and tracked by the
// whole pipeline (`ocelli track`), the tracked centres turned into the part
// (surface/probe_surface.h), the part compared with the simulator's. Done-when of the
// probe: RMS deviation <= 0.1 mm, max <= 0.5 mm, outside the flagged region (the step's
// inside corner, which a 20 mm ball cannot reach).
#include <gtest/gtest.h>

#include "ocelli/app/run_tracking.h"
#include "ocelli/sim/probe_parts.h"
#include "ocelli/surface/probe_surface.h"

namespace ocelli {
namespace {

TEST(ProbePipeline, TrackedCentresGiveTheKnownParts) {
  for (const std::string& name : ProbePartNames()) {
    SCOPED_TRACE(name);
    TrackRunOptions o;
    o.source = "sim:builtin:" + name;
    Result<TrackRunResult> run = RunTracking(o);
    ASSERT_TRUE(run.ok()) << run.status().message();
    EXPECT_EQ(run->summary["coverage"].get<double>(), 1.0);
    std::vector<Eigen::Vector3d> centres;
    for (const TrackRow& r : run->tracks) centres.push_back(r.p_mm);
    ProbeSurfaceOptions po;
    po.probe_radius_mm = 10;  // the papers' 20 mm sphere
    Result<ProbeSurface> s = PartFromProbeCentres(centres, po);
    ASSERT_TRUE(s.ok()) << s.status().message();
    Result<ProbePart> part = ProbePartByName(name);
    ASSERT_TRUE(part.ok());
    const MeshDeviation d =
        DeviationFromPart(*s, [&](const Eigen::Vector3d& p) { return part->DistanceMm(p); });
    std::printf("%s: %zu centres, %zu triangles, %d flagged; deviation RMS %.4f mm, max %.4f mm\n",
                name.c_str(), centres.size(), s->part.faces.size(), s->flagged_vertices, d.rms_mm,
                d.max_mm);
    EXPECT_LE(d.rms_mm, 0.1);
    EXPECT_LE(d.max_mm, 0.5);
    EXPECT_EQ(s->flagged_vertices > 0, part->kind == ProbePart::Kind::kStep);
  }
}

}  // namespace
}  // namespace ocelli
