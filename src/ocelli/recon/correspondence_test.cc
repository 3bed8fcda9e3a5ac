#include "ocelli/recon/correspondence.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "ocelli/sim/synthetic.h"
#include "ocelli/util/check.h"

namespace ocelli {
namespace {

using Method = CorrespondenceOptions::Method;

// n points in a cube, at least min_spacing_mm apart. With a rig, also at least
// min_image_px apart in the image of every camera that sees both: closer than a few
// noise sigmas, two markers' detections in that camera are interchangeable within the
// noise, and which marker gets which is not a truth a test can check.
std::vector<Eigen::Vector3d> RandomPoints(int n, double half_extent_mm, double min_spacing_mm,
                                          std::mt19937_64* rng, const Rig* rig = nullptr,
                                          double min_image_px = 0) {
  std::uniform_real_distribution<double> u(-half_extent_mm, half_extent_mm);
  std::vector<Eigen::Vector3d> pts;
  while (static_cast<int>(pts.size()) < n) {
    // One draw a statement: the order of a call's arguments is unspecified (GCC draws
    // z first, clang x), and the scene must not depend on the compiler.
    const double x = u(*rng);
    const double y = u(*rng);
    const double z = u(*rng);
    const Eigen::Vector3d p(x, y, z);
    bool ok = true;
    for (const auto& q : pts) ok = ok && (p - q).norm() >= min_spacing_mm;
    for (size_t c = 0; rig != nullptr && ok && c < rig->cameras.size(); ++c) {
      const auto a = rig->cameras[c].ImgFromWorld(p);
      for (size_t k = 0; a && ok && k < pts.size(); ++k) {
        const auto b = rig->cameras[c].ImgFromWorld(pts[k]);
        ok = !b || (*a - *b).norm() >= min_image_px;
      }
    }
    if (ok) pts.push_back(p);
  }
  return pts;
}

std::vector<int64_t> Iota(int n) {
  std::vector<int64_t> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

// The truth of a group: the 2-D track ids of its members, which the synthetic frame set
// sets to the marker index. A pure group has one id; returns -1 otherwise.
int64_t GroupTruth(const FrameSet& fs, const CorrespondenceResult& r,
                   const CorrespondenceGroup& g) {
  std::set<int64_t> ids;
  for (const ObservationRef& m : r.Members(g)) {
    ids.insert(fs.cameras[m.frame_camera].observations[m.observation].track_id.value);
  }
  return ids.size() == 1 ? *ids.begin() : -1;
}

// Every marker of the truth in exactly one group, every group pure and complete (all
// the cameras that see the marker).
void ExpectPerfectGrouping(const FrameSet& fs, const CorrespondenceResult& r, int n_markers) {
  std::map<int64_t, int> seen_by;  // marker -> number of observations in the frame set
  for (const auto& co : fs.cameras) {
    for (const auto& o : co.observations) ++seen_by[o.track_id.value];
  }
  std::set<int64_t> found;
  for (const auto& g : r.groups) {
    const int64_t truth = GroupTruth(fs, r, g);
    ASSERT_GE(truth, 0) << "impure group";
    EXPECT_TRUE(found.insert(truth).second) << "marker " << truth << " twice";
    EXPECT_EQ(g.size(), seen_by[truth]) << "marker " << truth << " incomplete";
  }
  EXPECT_EQ(static_cast<int>(found.size()), n_markers);
  EXPECT_EQ(r.unused_observations, 0);
}

class CorrespondenceMethods : public ::testing::TestWithParam<Method> {};

TEST_P(CorrespondenceMethods, NewMarkersFromScratch) {
  for (int n : {3, 12}) {
    std::mt19937_64 rng(11);
    const Rig rig = MakeRingRig(SyntheticRigOptions{});
    const auto pts = RandomPoints(n, 150, 30, &rng);
    const auto ids = Iota(n);
    const FrameSet fs =
        MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, SyntheticObservationOptions{}, &rng);
    CorrespondenceOptions o;
    o.method = GetParam();
    MultiViewCorrespondence corr(rig, o);
    CorrespondenceResult r;
    corr.Compute(fs, {}, &r);
    std::printf(
        "%s form, %d new markers, 4 cameras: %zu found in one frame set, %d nodes, %d goals\n",
        GetParam() == Method::kPaper ? "paper" : "fast", n, r.groups.size(), r.nodes, r.goals);
    if (GetParam() == Method::kPaper && n > 3) {
      // The paper's single search stops at max_goals inside the subtree of the first
      // detections: few new markers per frame set. Those it returns must be right.
      for (const auto& g : r.groups) EXPECT_GE(GroupTruth(fs, r, g), 0);
      EXPECT_GE(r.groups.size(), 1u);
    } else {
      // 3 markers x 4 cameras: the whole tree has 4^4 = 256 goals, below max_goals.
      ExpectPerfectGrouping(fs, r, n);
    }
    for (const auto& g : r.groups) {
      EXPECT_FALSE(g.marker_id.valid());
      const int64_t truth = GroupTruth(fs, r, g);
      if (truth >= 0) {
        EXPECT_LT((g.intersection - pts[truth]).norm(), 2.0);
      }
    }
  }
}

TEST_P(CorrespondenceMethods, EstimatedObjectsTakeTheirIds) {
  std::mt19937_64 rng(12);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  const auto pts = RandomPoints(12, 150, 30, &rng);
  const auto ids = Iota(12);
  FrameSet fs = MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, SyntheticObservationOptions{}, &rng);
  // The tracker knows markers 100 + k near (3 mm off) their truth; the 2-D tracks of
  // markers 0..9 carry the ids, those of 10 and 11 do not (new 2-D tracks).
  std::vector<PredictedMarker> predicted;
  for (int k = 0; k < 10; ++k) {
    predicted.push_back({MarkerId(100 + k), pts[k] + Eigen::Vector3d(3, 0, 0)});
  }
  for (auto& co : fs.cameras) {
    for (auto& ob : co.observations) {
      if (ob.track_id.value < 10) ob.marker_id = MarkerId(100 + ob.track_id.value);
    }
  }
  CorrespondenceOptions o;
  o.method = GetParam();
  MultiViewCorrespondence corr(rig, o);
  CorrespondenceResult r;
  corr.Compute(fs, predicted, &r);
  if (GetParam() == Method::kFast) {
    ExpectPerfectGrouping(fs, r, 12);
  } else {
    // The paper's null object takes every detection, the identified ones too, so its
    // first max_goals goals may all lie under an identified detection: the known
    // markers are all found, the new ones when the search reaches them.
    int known = 0;
    for (const auto& g : r.groups) known += g.marker_id.valid() ? 1 : 0;
    EXPECT_EQ(known, 10);
  }
  for (const auto& g : r.groups) {
    ASSERT_GE(GroupTruth(fs, r, g), 0);
    const int64_t truth = GroupTruth(fs, r, g);
    if (truth < 10) {
      EXPECT_EQ(g.marker_id, MarkerId(100 + truth));
    } else {
      EXPECT_FALSE(g.marker_id.valid());
    }
  }
}

// The marker id of a detection finds its estimated object whether the tracker's ids are
// compact (a table over them) or spread far apart (a search), and ids no estimated
// object has (below, inside and beyond the others) find none: those detections make new
// markers. Ground truth: the synthetic 2-D track ids.
TEST(Correspondence, MarkerIdsFindTheirEstimatesCompactOrSpread) {
  std::mt19937_64 rng(13);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  const auto pts = RandomPoints(13, 150, 30, &rng);
  const FrameSet base =
      MakeSyntheticFrameSet(rig, pts, Iota(13), 0, 0.0, SyntheticObservationOptions{}, &rng);
  struct Ids {
    const char* name;
    int64_t known[10];
    int64_t unknown[3];  // on markers 10, 11, 12
  };
  const Ids cases[] = {
      {"compact", {100, 101, 102, 103, 104, 105, 106, 107, 108, 109}, {99, 110, 5000}},
      {"compact, a gap", {100, 101, 102, 104, 105, 106, 107, 108, 109, 111}, {103, 110, 0}},
      {"spread",
       {1, 1000000007, 2000000014, 3000000021, 4000000028, 5000000035, 6000000042, 7000000049,
        8000000056, 4611686018427387904},
       {0, 2, 9000000000000000000}},
  };
  for (const Ids& c : cases) {
    SCOPED_TRACE(c.name);
    FrameSet fs = base;
    std::vector<PredictedMarker> predicted;
    for (int k = 0; k < 10; ++k) {
      predicted.push_back({MarkerId(c.known[k]), pts[k] + Eigen::Vector3d(3, 0, 0)});
    }
    for (auto& co : fs.cameras) {
      for (auto& ob : co.observations) {
        const int64_t k = ob.track_id.value;
        ob.marker_id = MarkerId(k < 10 ? c.known[k] : c.unknown[k - 10]);
      }
    }
    MultiViewCorrespondence corr(rig, CorrespondenceOptions{});
    CorrespondenceResult r;
    corr.Compute(fs, predicted, &r);
    ExpectPerfectGrouping(fs, r, 13);
    for (const auto& g : r.groups) {
      const int64_t truth = GroupTruth(fs, r, g);
      ASSERT_GE(truth, 0);
      if (truth < 10) {
        EXPECT_EQ(g.marker_id, MarkerId(c.known[truth]));
      } else {
        EXPECT_FALSE(g.marker_id.valid()) << "marker " << truth;
      }
    }
  }
}

TEST_P(CorrespondenceMethods, HiddenCamerasAndMinimumCameras) {
  std::mt19937_64 rng(13);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  const auto pts = RandomPoints(3, 150, 50, &rng);
  const auto ids = Iota(3);
  // Marker 0 seen by all 4, marker 1 by 3 (camera 2 hidden), marker 2 by 2 only.
  std::vector<std::vector<int>> hidden = {{}, {2}, {0, 3}};
  FrameSet fs =
      MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, SyntheticObservationOptions{}, &rng, hidden);
  CorrespondenceOptions o;
  o.method = GetParam();
  MultiViewCorrespondence corr(rig, o);
  CorrespondenceResult r;
  corr.Compute(fs, {}, &r);
  // A new marker needs more than n_min_cameras_new = 2 cameras: marker 2 is not one.
  std::set<int64_t> found;
  for (const auto& g : r.groups) found.insert(GroupTruth(fs, r, g));
  EXPECT_EQ(found, (std::set<int64_t>{0, 1}));
  // Known marker 2 (its 2-D tracks carry id 7) goes on with two cameras.
  for (auto& co : fs.cameras) {
    for (auto& ob : co.observations) {
      if (ob.track_id.value == 2) ob.marker_id = MarkerId(7);
    }
  }
  std::vector<PredictedMarker> predicted = {{MarkerId(7), pts[2]}};
  corr.Compute(fs, predicted, &r);
  found.clear();
  for (const auto& g : r.groups) {
    found.insert(GroupTruth(fs, r, g));
    if (GroupTruth(fs, r, g) == 2) {
      EXPECT_EQ(g.marker_id, MarkerId(7));
    }
  }
  EXPECT_EQ(found, (std::set<int64_t>{0, 1, 2}));
}

// The 2-D tracks of markers 0 and 1 in camera 2 swapped ids (a 2-D tracker's mistake
// where their images crossed). Ground truth: the track ids. The fast form drops the
// swapped rays from both known markers and keeps them, with their ids, on 3 cameras.
TEST(Correspondence, FastFormDropsASwappedTwoDTrack) {
  std::mt19937_64 rng(15);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  const auto pts = RandomPoints(3, 150, 60, &rng);
  const auto ids = Iota(3);
  FrameSet fs = MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, SyntheticObservationOptions{}, &rng);
  std::vector<PredictedMarker> predicted;
  for (int k = 0; k < 3; ++k) predicted.push_back({MarkerId(k), pts[k]});
  for (int c = 0; c < 4; ++c) {
    for (auto& ob : fs.cameras[c].observations) {
      int64_t id = ob.track_id.value;
      if (c == 2 && id < 2) id = 1 - id;
      ob.marker_id = MarkerId(id);
    }
  }
  MultiViewCorrespondence corr(rig, CorrespondenceOptions{});
  CorrespondenceResult r;
  corr.Compute(fs, predicted, &r);
  ASSERT_EQ(r.groups.size(), 3u);
  for (const auto& g : r.groups) {
    const int64_t truth = GroupTruth(fs, r, g);
    ASSERT_GE(truth, 0);
    EXPECT_EQ(g.marker_id, MarkerId(truth));
    EXPECT_EQ(g.size(), truth < 2 ? 3 : 4);
  }
  EXPECT_EQ(r.unused_observations, 2);
}

INSTANTIATE_TEST_SUITE_P(Forms, CorrespondenceMethods,
                         ::testing::Values(Method::kPaper, Method::kFast), [](const auto& info) {
                           return info.param == Method::kPaper ? "Paper" : "Fast";
                         });

// 100 new markers, 16 cameras, 0.2 px noise: every marker grouped whole and pure. The
// markers are at least 2 px (10 noise sigmas) apart in every image: 100 markers in a
// ~400 px cloud put some pair within 1 px in some camera, where a detection can be
// nearer the other marker's image than its own and the seeded form's first seed takes
// it. Measured over seeds 1-200 (with GCC's and with clang's noise draws): 31-34 seeds
// with a swapped detection without the bound, 0-3 at 1 px, none at 2 or 3 px.
TEST(Correspondence, ManyMarkersManyCamerasFast) {
  std::mt19937_64 rng(14);
  SyntheticRigOptions ro;
  ro.num_cameras = 16;
  ro.distance_mm = 2500;
  ro.focal_px = 1000;
  const Rig rig = MakeRingRig(ro);
  const auto pts = RandomPoints(100, 400, 30, &rng, &rig, 2.0);
  const auto ids = Iota(100);
  const FrameSet fs =
      MakeSyntheticFrameSet(rig, pts, ids, 0, 0.0, SyntheticObservationOptions{}, &rng);
  CorrespondenceOptions o;
  MultiViewCorrespondence corr(rig, o);
  CorrespondenceResult r;
  corr.Compute(fs, {}, &r);
  ExpectPerfectGrouping(fs, r, 100);
}

// Truth: 3 markers 1 m apart seen by 3 cameras 15 m away (1280x720, f = 1000 px, so a
// pixel is 15 mm there), detections with N(0, 2 px) noise: a ray misses the marker by
// ~40 mm, ten times the fixed 4 mm agreement. With the detection noise given, the
// thresholds widen with it and the range, and every marker of 50 frame sets is grouped
// whole and pure; with the fixed thresholds (gate_sigmas 0) almost none is. The markers
// are also 20 px (10 noise sigmas) apart in every image: 1 m apart in space can be 7 px
// in an image, where swapping the two detections of that camera fits as well as the
// truth (chi-square 7.2 against 7.1 in one such frame set). Measured over seeds
// 1-1000 (GCC's and clang's noise draws): 994-995 group all 150 (the others 147-149: a
// ray beyond the 3-sigma gate, or three markers' rays meeting within it); without the
// 20 px bound 717 do.
TEST(Correspondence, FarNoisyCamerasGroupWithTheNoiseGiven) {
  SyntheticRigOptions ro;
  ro.num_cameras = 3;
  ro.width = 1280;
  ro.height = 720;
  ro.focal_px = 1000;
  ro.distance_mm = 15000;
  ro.height_mm = 3000;
  const Rig rig = MakeRingRig(ro);
  SyntheticObservationOptions so;
  so.noise_px = 2.0;
  auto grouped = [&](double gate_sigmas) {
    CorrespondenceOptions o;
    o.sigma_px = 2.0;
    o.gate_sigmas = gate_sigmas;
    MultiViewCorrespondence corr(rig, o);
    std::mt19937_64 rng(4);
    int whole = 0;
    for (int f = 0; f < 50; ++f) {
      const auto pts = RandomPoints(3, 1500, 1000, &rng, &rig, 20.0);
      const FrameSet fs = MakeSyntheticFrameSet(rig, pts, Iota(3), f, f / 25.0, so, &rng);
      CorrespondenceResult r;
      corr.Compute(fs, {}, &r);
      for (const auto& g : r.groups) whole += GroupTruth(fs, r, g) >= 0 && g.size() == 3;
    }
    return whole;
  };
  const int widened = grouped(3.0), fixed = grouped(0.0);
  std::printf("15 m, 2 px noise: %d / 150 markers grouped widened, %d fixed\n", widened, fixed);
  EXPECT_EQ(widened, 150);
  EXPECT_LT(fixed, 15);
}

TEST(Correspondence, OptionsValidate) {
  CorrespondenceOptions o;
  EXPECT_EQ(o.Validate(), "");
  o.d_max_mm = 0;
  EXPECT_NE(o.Validate().find("d_max_mm"), std::string::npos);
  const Rig rig = MakeRingRig(SyntheticRigOptions{});
  EXPECT_THROW({ MultiViewCorrespondence c(rig, o); }, CheckError);
}

}  // namespace
}  // namespace ocelli
