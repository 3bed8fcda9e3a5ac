#include "ocelli/sim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ocelli/sim/stylus_scenarios.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

Scenario Builtin(const std::string& name) {
  Result<Scenario> s = LoadScenario("builtin:" + name);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return std::move(s).value();
}

std::string TempDir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  ("ocelli_sim_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

std::string WriteFile(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ScenarioTest, BuiltinsAllLoadAndValidate) {
  const std::vector<std::string> names = BuiltinScenarioNames();
  // 7 motions x {1, 3} + board + 3 harder ones + 3 bodies + 5 probe parts + 4 stylus + 4
  // in the room + the far ball + the studio
  EXPECT_EQ(names.size(), 36u);
  for (const std::string& n : names) {
    const Scenario s = Builtin(n);
    EXPECT_EQ(s.Validate(), "") << n;
    const size_t cameras = (n.rfind("room-", 0) == 0 || n == "studio-8") ? 8u
                           : n == "ball-far-3"                           ? 3u
                                                                         : 4u;
    EXPECT_EQ(s.rig.cameras.size(), cameras) << n;
    EXPECT_GT(s.NumFrames(), 1) << n;
  }
  Result<Scenario> bad = LoadScenario("builtin:paper-circle-xx-3");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("unknown built-in scenario 'paper-circle-xx-3'"),
            std::string::npos);
  EXPECT_NE(bad.status().message().find("paper-helix-z-1"), std::string::npos);  // lists the names
}

// The stylus scenarios' truth: the tip stays on the pivot while the stylus turns about
// two axes, and rests on each touch point (on the artefact, offset by the tip ball) for
// the whole of its dwell.
TEST(ScenarioTest, StylusScenariosKeepTheirTipWhereTheTruthSays) {
  Result<StylusScenario> pivot = BuildStylusScenario("stylus-pivot");
  ASSERT_TRUE(pivot.ok());
  const SphereBody& b = pivot->scenario.bodies.at(0);
  double max_tilt = 0;
  const Eigen::Quaterniond q0 = b.WorldFromBodyAt(0).rotation;
  for (int k = 0; k < pivot->scenario.NumFrames(); ++k) {
    const Rigid3d pose = b.WorldFromBodyAt(pivot->scenario.FrameTime(k));
    EXPECT_LT((pose * pivot->truth.tip_in_body_mm - pivot->truth.pivot_in_world_mm).norm(), 1e-9);
    max_tilt = std::max(max_tilt, pose.rotation.angularDistance(q0));
  }
  EXPECT_GT(max_tilt, 0.5);  // radians: it really turns
  for (const char* name : {"stylus-sphere-50", "stylus-plane", "stylus-cylinder-40"}) {
    Result<StylusScenario> s = BuildStylusScenario(name);
    ASSERT_TRUE(s.ok()) << name;
    const StylusTruth& t = s->truth;
    ASSERT_EQ(t.dwells_s.size(), t.touch_tips_mm.size());
    ASSERT_GE(t.touch_tips_mm.size(), 9u);
    const SphereBody& body = s->scenario.bodies.at(0);
    for (size_t k = 0; k < t.dwells_s.size(); ++k) {
      for (double f : {0.0, 0.5, 1.0}) {
        const double time = t.dwells_s[k].first + f * (t.dwells_s[k].second - t.dwells_s[k].first);
        EXPECT_LT((body.WorldFromBodyAt(time) * t.tip_in_body_mm - t.touch_tips_mm[k]).norm(),
                  1e-9);
      }
      const Eigen::Vector3d d = t.touch_tips_mm[k] - t.artefact_point_mm;
      if (t.artefact == "sphere") {
        EXPECT_NEAR(d.norm(), t.artefact_radius_mm + t.tip_radius_mm, 1e-9);
      } else if (t.artefact == "cylinder") {
        const Eigen::Vector3d e = d - d.dot(t.artefact_normal) * t.artefact_normal;
        EXPECT_NEAR(e.norm(), t.artefact_radius_mm + t.tip_radius_mm, 1e-9);
      } else {
        EXPECT_NEAR(d.dot(t.artefact_normal), t.tip_radius_mm, 1e-9);
      }
    }
    EXPECT_GT(s->scenario.duration_s, t.dwells_s.back().second);
  }
}

// The same motions from YAML: a stylus turning about its tip (spin, wobble, the trajectory
// point) and a polyline that dwells.
TEST(ScenarioTest, YamlTrajectoryPointWobbleAndDwells) {
  const std::string text = R"(rig: builtin:paper
bodies:
  - name: stylus
    radius_mm: 8
    offsets_mm: [[0, 0, 0], [-60, 25, 35], [35, 5, 20], [45, 30, 65]]
    trajectory_point_mm: [0, 0, -120]
    orientation_deg: [30, 0, 0]
    spin: {axis: [0, 0, 1], rad_per_s: 0.6}
    wobble: {axis: [0.3, 1, 0], amplitude_deg: 25, rad_per_s: 2}
    trajectory: {type: static, position_mm: [20, -10, -70]}
  - radius_mm: 5
    trajectory:
      type: polyline
      waypoints_mm: [[0, 0, 0], [40, 0, 0], [40, 30, 0]]
      speed_mm_per_s: 20
      dwell_s: [0, 1.5, 0]
duration_s: 6
)";
  Result<Scenario> s = ParseScenarioYaml(text, "stylus.yaml", ".");
  ASSERT_TRUE(s.ok()) << s.status().message();
  const SphereBody& stylus = s->bodies[0];
  for (double t : {0.0, 1.3, 2.9, 5.5}) {
    const Rigid3d pose = stylus.WorldFromBodyAt(t);
    EXPECT_LT((pose * Eigen::Vector3d(0, 0, -120) - Eigen::Vector3d(20, -10, -70)).norm(), 1e-9);
  }
  EXPECT_GT(
      stylus.WorldFromBodyAt(0.8).rotation.angularDistance(stylus.WorldFromBodyAt(0).rotation),
      0.3);
  const Trajectory& tr = s->bodies[1].trajectory;
  EXPECT_NEAR(tr.Duration(), 2 + 1.5 + 1.5, 1e-12);
  for (double t : {2.0, 2.7, 3.5})
    EXPECT_LT((tr.PositionAt(t) - Eigen::Vector3d(40, 0, 0)).norm(), 1e-9);
  EXPECT_LT((tr.PositionAt(4.25) - Eigen::Vector3d(40, 15, 0)).norm(), 1e-9);
  const std::string bad = R"(rig: builtin:paper
bodies:
  - radius_mm: 5
    trajectory: {type: polyline, waypoints_mm: [[0, 0, 0], [1, 0, 0]], speed_mm_per_s: 2, dwell_s: [1]}
)";
  Result<Scenario> b = ParseScenarioYaml(bad, "bad.yaml", ".");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("dwell_s needs one value per waypoint"), std::string::npos)
      << b.status().message();
}

// Truth: the papers' numbers (s-curve 20 mm/s^2, 40 mm/s, 300 mm; circle r = 100 mm at
// 0.05 rad/s; helix r = 100 mm, 200 mm at 2.5 mm/s), checked on the generated frames.
TEST(ScenarioTest, PaperMotionsHaveThePapersParameters) {
  const Scenario sc = Builtin("paper-scurve-y-1");
  EXPECT_NEAR(sc.duration_s, 2 * 2.0 + 220.0 / 40.0, 1e-9);  // 2 s ramps, 5.5 s cruise
  const Eigen::Vector3d a = sc.Frame(0).spheres[0].center_in_world;
  const Eigen::Vector3d b = sc.Frame(sc.NumFrames() - 1).spheres[0].center_in_world;
  EXPECT_NEAR((b - a).norm(), 300.0, 1e-6);
  EXPECT_NEAR((b - a).normalized().y(), 1.0, 1e-12);
  double vmax = 0;
  for (int k = 0; k < sc.NumFrames(); ++k)
    vmax = std::max(vmax, sc.Frame(k).spheres[0].velocity_mm_per_s.norm());
  EXPECT_NEAR(vmax, 40.0, 1e-3);
  // Acceleration 20 mm/s^2 during the ramp: v(1 s) = 20 mm/s.
  EXPECT_NEAR(sc.Frame(30).spheres[0].velocity_mm_per_s.norm(), 20.0, 1e-3);

  const Scenario circle = Builtin("paper-circle-yz-3");
  EXPECT_EQ(circle.Frame(0).spheres.size(), 3u);
  for (int k : {0, 100, 1000}) {
    const SimFrame f = circle.Frame(k);
    const Eigen::Vector3d mid = f.spheres[1].center_in_world;
    EXPECT_NEAR(std::hypot(mid.y(), mid.z()), 100.0, 1e-9);
    EXPECT_NEAR(mid.x(), 0.0, 1e-9);
    EXPECT_NEAR(f.spheres[1].velocity_mm_per_s.norm(), 100.0 * 0.05, 1e-6);  // r * omega
    EXPECT_NEAR((f.spheres[2].center_in_world - f.spheres[0].center_in_world).norm(), 100.0, 1e-9);
    EXPECT_DOUBLE_EQ(f.spheres[0].radius_mm, 10.0);
  }
  const Scenario helix = Builtin("paper-helix-x-1");
  EXPECT_NEAR(helix.duration_s, 80.0, 1e-9);
  const Eigen::Vector3d h0 = helix.Frame(0).spheres[0].center_in_world;
  const Eigen::Vector3d h1 = helix.Frame(helix.NumFrames() - 1).spheres[0].center_in_world;
  EXPECT_NEAR(h1.x() - h0.x(), 200.0, 1e-9);
  EXPECT_NEAR(std::hypot(h1.y(), h1.z()), 100.0, 1e-9);
  EXPECT_NEAR(h1.y(), 100 * std::cos(80 * 0.05), 1e-9);  // 4 rad turned
  EXPECT_NEAR(h1.z(), 100 * std::sin(80 * 0.05), 1e-9);
}

// Truth: cv::projectPoints with each camera's matrix and distortion coefficients.
TEST(ScenarioTest, TruthProjectionsMatchOpenCV) {
  const Scenario s = Builtin("paper-helix-z-3");
  for (int k : {0, 700, 2399}) {
    const SimFrame f = s.Frame(k);
    const std::vector<SphereTruth2d> t2 = s.Truth2d(k);
    ASSERT_EQ(t2.size(), f.spheres.size() * s.rig.cameras.size());
    for (const SphereTruth2d& t : t2) {
      const Camera& cam = *s.rig.Find(t.camera);
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (const SphereInstance& sp : f.spheres) {
        if (sp.marker == t.marker) p = sp.center_in_world;
      }
      cv::Mat K, R;
      cv::eigen2cv(cam.CalibrationMatrix(), K);
      cv::eigen2cv(cam.cam_from_world.RotationMatrix(), R);
      cv::Mat rvec, tvec;
      cv::Rodrigues(R, rvec);
      cv::eigen2cv(cam.cam_from_world.translation, tvec);
      std::vector<cv::Point3d> obj = {cv::Point3d(p.x(), p.y(), p.z())};
      std::vector<cv::Point2d> img;
      cv::projectPoints(obj, rvec, tvec, K, cam.OpenCVDistortion(), img);
      ASSERT_TRUE(t.uv_px.has_value());
      EXPECT_NEAR(t.uv_px->x(), img[0].x, 1e-6);
      EXPECT_NEAR(t.uv_px->y(), img[0].y, 1e-6);
    }
  }
}

// The papers' motions stay in every camera's view, whole and unoccluded, over their
// whole run (the papers' four cameras all saw the target).
TEST(ScenarioTest, PaperMotionsVisibleInAllCameras) {
  for (const std::string& n : BuiltinScenarioNames()) {
    if (n.rfind("paper-", 0) != 0 || n == "paper-board") continue;
    const Scenario s = Builtin(n);
    const int step = std::max(1, s.NumFrames() / 40);
    for (int k = 0; k < s.NumFrames(); k += step) {
      for (const SphereTruth2d& t : s.Truth2d(k)) {
        EXPECT_TRUE(t.visibility.visible)
            << n << " frame " << k << " camera " << t.camera << " marker " << t.marker;
      }
    }
  }
}

TEST(ScenarioTest, HarderScenariosDoWhatTheySay) {
  // crossing-12: twelve markers, never interpenetrating, whose images cross.
  const Scenario c = Builtin("crossing-12");
  double min_sep = 1e9;
  int invisible = 0, total = 0;
  for (int k = 0; k < c.NumFrames(); k += 3) {
    const SimFrame f = c.Frame(k);
    ASSERT_EQ(f.spheres.size(), 12u);
    for (size_t i = 0; i < f.spheres.size(); ++i) {
      for (size_t j = i + 1; j < f.spheres.size(); ++j) {
        min_sep =
            std::min(min_sep, (f.spheres[i].center_in_world - f.spheres[j].center_in_world).norm());
      }
    }
    for (const SphereTruth2d& t : c.Truth2d(k)) {
      ++total;
      EXPECT_TRUE(t.visibility.inside_image);
      if (!t.visibility.visible) ++invisible;
    }
  }
  EXPECT_GT(min_sep, 29.0);         // 3 radii: the spheres never touch
  EXPECT_GT(invisible, 0);          // images do overlap sometimes
  EXPECT_LT(invisible, total / 5);  // but not most of the time

  // occlusion-3: each occluder hides markers from one camera for a while, but every
  // marker stays visible in at least two cameras (so it can be reconstructed).
  const Scenario o = Builtin("occlusion-3");
  std::map<int64_t, int> hidden_per_camera;
  for (int k = 0; k < o.NumFrames(); k += 2) {
    std::map<int64_t, int> seen_by;
    for (const SphereTruth2d& t : o.Truth2d(k)) {
      EXPECT_TRUE(t.visibility.inside_image);
      if (t.visibility.visible) {
        ++seen_by[t.marker.value];
      } else {
        ++hidden_per_camera[t.camera.value];
      }
    }
    for (int64_t m = 0; m < 3; ++m) EXPECT_GE(seen_by[m], 2) << "frame " << k << " marker " << m;
  }
  EXPECT_GT(hidden_per_camera[0], 0);
  EXPECT_GT(hidden_per_camera[2], 0);

  // fast-3: metres per second at 400 fps with motion blur.
  const Scenario fast = Builtin("fast-3");
  EXPECT_GE(fast.fps, 300);
  EXPECT_GT(fast.render.exposure_s, 0);
  double vmax = 0;
  for (const SphereInstance& s : fast.Frame(5).spheres)
    vmax = std::max(vmax, s.velocity_mm_per_s.norm());
  EXPECT_GT(vmax, 1000.0);
  EXPECT_NEAR(vmax, 8.0 * 170.0, 1.0);  // outer sphere at 170 mm from the centre
}

TEST(ScenarioTest, RenderingIsDeterministicPerFrameAndCamera) {
  const Scenario s = Builtin("paper-circle-xy-3");
  const std::vector<cv::Mat> a = s.RenderFrame(17, 5);
  const std::vector<cv::Mat> b = s.RenderFrame(17, 5);
  const std::vector<cv::Mat> c = s.RenderFrame(17, 6);
  ASSERT_EQ(a.size(), 4u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].type(), CV_8UC1);
    EXPECT_EQ(a[i].cols, 640);
    EXPECT_EQ(a[i].rows, 480);
    EXPECT_EQ(cv::norm(a[i], b[i], cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(a[i], c[i], cv::NORM_INF), 0.0);
    // A node rendering one camera alone gets the same image.
    EXPECT_EQ(cv::norm(a[i], s.RenderCamera(17, static_cast<int>(i), 5), cv::NORM_INF), 0.0);
  }
  // Cameras get different noise.
  EXPECT_NE(FrameCameraSeed(5, 17, CameraId(0)), FrameCameraSeed(5, 17, CameraId(1)));
  EXPECT_NE(FrameCameraSeed(5, 17, CameraId(0)), FrameCameraSeed(5, 18, CameraId(0)));
}

TEST(ScenarioTest, YamlScenarioParses) {
  const std::string dir = TempDir("yaml");
  const std::string path = WriteFile(dir, "s.yaml", R"(
name: two bodies
fps: 50
duration_s: 2
render: {appearance: lit_ball, noise_sigma: 0.5}
bodies:
  - radius_mm: 8
    offsets_mm: [[0, 0, 0], [40, 0, 0]]
    markers: [7, 9]
    spin: {axis: [0, 0, 1], rad_per_s: 1.0}
    trajectory: {type: helix, axis: z, radius_mm: 50, rad_per_s: 0.5, axial_mm_per_s: 10, length_mm: 100}
  - radius_mm: 10
    trajectory: {type: linear, start_mm: [0, 0, 0], velocity_mm_per_s: [10, 0, 0]}
occluders:
  - {shape: box, center_mm: [0, 0, 300], half_extents_mm: [10, 10, 10], rotation_deg: [0, 0, 30]}
)");
  Result<Scenario> r = LoadScenario(path);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Scenario& s = *r;
  EXPECT_EQ(s.name, "two bodies");
  EXPECT_EQ(s.NumFrames(), 101);
  EXPECT_EQ(s.render.appearance, Appearance::kLitBall);
  ASSERT_EQ(s.bodies.size(), 2u);
  EXPECT_EQ(s.bodies[0].markers, (std::vector<MarkerId>{MarkerId(7), MarkerId(9)}));
  EXPECT_EQ(s.bodies[1].markers, (std::vector<MarkerId>{MarkerId(10)}));  // next free id
  const SimFrame f = s.Frame(50);                                         // t = 1 s
  ASSERT_EQ(f.spheres.size(), 3u);
  EXPECT_NEAR((f.spheres[2].center_in_world - Eigen::Vector3d(10, 0, 0)).norm(), 0, 1e-9);
  // Body 0: helix at t = 1 plus the offset turned by the spin (1 rad).
  const Eigen::Vector3d origin(50 * std::cos(0.5), 50 * std::sin(0.5), -50 + 10);
  EXPECT_NEAR((f.spheres[1].center_in_world - origin -
               40 * Eigen::Vector3d(std::cos(1.0), std::sin(1.0), 0))
                  .norm(),
              0, 1e-9);
  ASSERT_EQ(s.occluders.size(), 1u);
}

// `base:` derives from a built-in: scalars and render keys override, lists replace.
TEST(ScenarioTest, YamlBaseOverridesABuiltin) {
  Result<Scenario> r = ParseScenarioYaml(
      "base: builtin:paper-circle-xy-3\nfps: 100\nrender: {noise_sigma: 3}\n", "derived.yaml", "");
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Scenario base = Builtin("paper-circle-xy-3");
  EXPECT_EQ(r->name, "derived.yaml");
  EXPECT_DOUBLE_EQ(r->fps, 100);
  EXPECT_DOUBLE_EQ(r->render.noise_sigma, 3);
  EXPECT_EQ(r->render.supersamples_per_axis, base.render.supersamples_per_axis);
  EXPECT_DOUBLE_EQ(r->duration_s, base.duration_s);
  EXPECT_EQ((r->Frame(500).spheres[1].center_in_world -
             base.Frame(500 * 30 / 100).spheres[1].center_in_world)
                .norm(),
            0.0);
  r = ParseScenarioYaml(
      "base: builtin:occlusion-3\nbodies:\n  - {radius_mm: 5, trajectory: {type: static, "
      "position_mm: [0, 0, 0]}}\n",
      "d2.yaml", "");
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->Frame(0).spheres.size(), 1u);
  EXPECT_EQ(r->occluders.size(), 2u);  // kept
  EXPECT_DOUBLE_EQ(r->duration_s, 10.0);
  r = ParseScenarioYaml("base: builtin:nope\n", "d3.yaml", "");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("d3.yaml:1: base: unknown built-in scenario 'nope'"),
            std::string::npos)
      << r.status().message();
}

// The example in docs/scenario-format.md is a valid scenario and means what it says.
TEST(ScenarioTest, DocsExampleParses) {
  std::string doc;
  ASSERT_TRUE(ReadTextFile(std::string(OCELLI_SOURCE_DIR) + "/docs/scenario-format.md", &doc));
  const size_t begin = doc.find("```yaml\n");
  ASSERT_NE(begin, std::string::npos);
  const size_t end = doc.find("```", begin + 8);
  const std::string yaml = doc.substr(begin + 8, end - begin - 8);
  Result<Scenario> r = ParseScenarioYaml(yaml, "scenario-format.md", "");
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->name, "two-wands");
  EXPECT_EQ(r->NumFrames(), 241);  // 4 s at 60 fps
  ASSERT_EQ(r->bodies.size(), 2u);
  EXPECT_EQ(r->bodies[1].markers, std::vector<MarkerId>{MarkerId(3)});
  EXPECT_EQ(r->occluders.size(), 2u);
  EXPECT_DOUBLE_EQ(r->render.exposure_s, 0.004);
  EXPECT_EQ(r->Frame(10).spheres.size(), 4u);
}

// Each bad file gives one message naming the file, the line and the key.
TEST(ScenarioTest, YamlErrorsNameFileLineAndKey) {
  const std::string dir = TempDir("yamlerr");
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"bodies:\n  - radius_mm: 10\n    trajectory: {type: circle, plane: xy, rad_per_s: 1}\n",
       "bad.yaml:3: bodies[0].trajectory.radius_mm: missing key"},
      {"fps: fast\nbodies: []\n", "bad.yaml:1: fps: expected a number, got 'fast'"},
      {"bodies:\n  - radius_mm: [1, 2]\n    trajectory: {type: static, position_mm: [0, 0, 0]}\n",
       "bad.yaml:2: bodies[0].radius_mm: expected a number"},
      {"bodies:\n  - radius_mm: 10\n    trajectory: {type: static, position_mm: [0, 0]}\n",
       "bad.yaml:3: bodies[0].trajectory.position_mm: expected a list of 3 numbers"},
      {"bodies:\n  - radius_mm: 10\n    trajectory: {type: spiral}\n",
       "bad.yaml:3: bodies[0].trajectory.type: unknown trajectory type 'spiral'"},
      {"fsp: 30\n", "bad.yaml:1: fsp: unknown key"},
      {"rig: builtin:nope\nbodies: []\n", "bad.yaml:1: rig: unknown built-in rig"},
      {"rig: missing_rig.yaml\n", "bad.yaml:1: rig: "},
      {"replay: {csv: nothere.csv}\n", "bad.yaml:1: replay.csv: "},
      {"bodies: [\n", "bad.yaml:"},
      {"fps: 30\n", "nothing to simulate"},
      {"bodies:\n  - radius_mm: 10\n    trajectory: {type: circle, radius_mm: 5, plane: xw, "
       "rad_per_s: 1}\n",
       "bad.yaml:3: bodies[0].trajectory: plane must be xy, yz or zx"},
  };
  for (const Case& c : cases) {
    const std::string path = WriteFile(dir, "bad.yaml", c.text);
    Result<Scenario> r = LoadScenario(path);
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.status().message().find(c.expect), std::string::npos)
        << "got: " << r.status().message() << "\nwant: " << c.expect;
    EXPECT_EQ(r.status().message().find('\n'), std::string::npos);  // one line
    EXPECT_NE(r.status().message().find(path.substr(0, path.size() - 8)), std::string::npos);
  }
  Result<Scenario> none = LoadScenario(dir + "/does_not_exist.yaml");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("does_not_exist.yaml"), std::string::npos);
}

// Odd shapes of YAML are errors, never crashes or exceptions.
TEST(ScenarioTest, OddYamlNeverThrows) {
  const std::vector<std::string> texts = {
      "bodies: 5\n",
      "render: [1]\n",
      "bodies: [{radius_mm: 10, trajectory: 7}]\n",
      "? [a, b]\n: 1\n",
      "board: {poses: [{}]}\n",
      "occluders: [{shape: box}]\n",
      "bodies: [{radius_mm: 10, markers: [a], trajectory: {type: static, position_mm: [0,0,0]}}]\n",
      "fps: -3\nbodies: []\n",
      "[1, 2, 3]\n",
      "",
      "bodies: [{radius_mm: .nan}]\n",
      "render: {supersamples_per_axis: 10000000000}\n",
      "board: {squares_x: -1, poses: []}\n",
      "replay: {csv: [1]}\n",
      "bodies:\n  - radius_mm: 1\n    spin: {axis: [0, 0, 0], rad_per_s: 1}\n"};
  for (const std::string& t : texts) {
    Result<Scenario> r = Scenario();
    EXPECT_NO_THROW(r = ParseScenarioYaml(t, "odd.yaml", "")) << t;
    EXPECT_FALSE(r.ok()) << t;
    if (!r.ok()) {
      EXPECT_EQ(r.status().message().rfind("odd.yaml", 0), 0u) << r.status().message();
    }
  }
}

// Truth: a hand-made recording with irregular time stamps, a marker that leaves and one
// that arrives; positions in between are the linear interpolation.
TEST(ScenarioTest, ReplaysRecordedMotion) {
  const std::string dir = TempDir("replay");
  WriteFile(dir, "rec.csv",
            "frame,time_s,marker,x_mm,y_mm,z_mm\n"
            "0,0.00,1,0,0,0\n"
            "0,0.00,2,100,0,0\n"
            "1,0.13,1,13,0,0\n"
            "1,0.13,2,100,13,0\n"
            "2,0.20,1,20,0,0\n"  // marker 2 gone from frame 2 on
            "3,0.41,1,41,0,-21\n"
            "3,0.41,5,0,50,0\n"  // marker 5 arrives
            "4,0.50,1,50,0,-30\n"
            "4,0.50,5,0,59,0\n");
  const std::string path =
      WriteFile(dir, "replay.yaml", "fps: 20\nreplay: {csv: rec.csv, radius_mm: 6}\n");
  Result<Scenario> r = LoadScenario(path);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Scenario& s = *r;
  EXPECT_EQ(s.NumFrames(), 11);  // 0.00 .. 0.50 s at 20 fps
  auto find = [](const SimFrame& f, int64_t m) -> const SphereInstance* {
    for (const SphereInstance& sp : f.spheres) {
      if (sp.marker.value == m) return &sp;
    }
    return nullptr;
  };
  // t = 0.10: marker 1 at x = 10 (between 0 and 13), marker 2 between its two samples.
  SimFrame f = s.Frame(2);
  ASSERT_NE(find(f, 1), nullptr);
  EXPECT_NEAR(find(f, 1)->center_in_world.x(), 10.0, 1e-9);
  EXPECT_NEAR(find(f, 1)->velocity_mm_per_s.x(), 100.0, 1e-6);
  ASSERT_NE(find(f, 2), nullptr);
  EXPECT_NEAR(find(f, 2)->center_in_world.y(), 10.0, 1e-9);
  EXPECT_DOUBLE_EQ(find(f, 2)->radius_mm, 6.0);
  EXPECT_EQ(find(f, 5), nullptr);
  // t = 0.15: marker 2 is gone (absent at 0.20), marker 1 interpolated on 0.13..0.20.
  f = s.Frame(3);
  EXPECT_EQ(find(f, 2), nullptr);
  EXPECT_NEAR(find(f, 1)->center_in_world.x(), 15.0, 1e-9);
  // t = 0.45: marker 1 between 0.41 and 0.50, marker 5 present.
  f = s.Frame(9);
  EXPECT_NEAR(find(f, 1)->center_in_world.z(), -25.0, 1e-9);
  ASSERT_NE(find(f, 5), nullptr);
  EXPECT_NEAR(find(f, 5)->center_in_world.y(), 54.0, 1e-9);
  // A broken recording: the error names file and line.
  WriteFile(dir, "rec.csv", "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,1,0,0,0\n1,0.1,1,zero,0,0\n");
  Result<Scenario> bad = LoadScenario(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("rec.csv:3: a field is not a number"), std::string::npos)
      << bad.status().message();
}

TEST(ScenarioTest, WriteSimulationWritesImagesAndTruth) {
  const std::string dir = TempDir("write");
  Scenario s = Builtin("paper-circle-xy-3");
  ASSERT_TRUE(WriteSimulation(s, dir, 3, 11).ok());
  Result<Rig> rig = ReadRig(dir + "/rig.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_EQ(rig->cameras.size(), 4u);
  const std::vector<cv::Mat> expect = s.RenderFrame(2, 11);
  for (int c = 0; c < 4; ++c) {
    const cv::Mat img =
        cv::imread(dir + "/cam" + std::to_string(c) + "/000002.png", cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty());
    EXPECT_EQ(img.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(img, expect[c], cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/cam0/000003.png"));
  std::string truth, truth2d;
  ASSERT_TRUE(ReadTextFile(dir + "/truth.csv", &truth));
  ASSERT_TRUE(ReadTextFile(dir + "/truth_2d.csv", &truth2d));
  const std::vector<std::string> lines = Split(Trim(truth), '\n');
  ASSERT_EQ(lines.size(), 1u + 3 * 3);
  EXPECT_EQ(lines[0], "frame,time_s,marker,x_mm,y_mm,z_mm");
  const std::vector<std::string> f = Split(lines[1], ',');
  ASSERT_EQ(f.size(), 6u);
  EXPECT_NEAR(std::stod(f[3]), s.Frame(0).spheres[0].center_in_world.x(), 1e-6);
  const std::vector<std::string> lines2 = Split(Trim(truth2d), '\n');
  EXPECT_EQ(lines2.size(), 1u + 3 * 3 * 4);
  EXPECT_EQ(lines2[0], "frame,camera,marker,u_px,v_px,visible");

  // The board scenario also writes the corners.
  const std::string bdir = TempDir("board");
  ASSERT_TRUE(WriteSimulation(Builtin("paper-board"), bdir, 2, 1).ok());
  std::string board;
  ASSERT_TRUE(ReadTextFile(bdir + "/board_truth.csv", &board));
  EXPECT_EQ(Split(Trim(board), '\n').size(), 1u + 2 * 49);
}

// Truth: the board's world corners projected into each camera; OpenCV's detector finds
// all 49 on every rendered view (so calibration can use every pose).
TEST(ScenarioTest, PaperBoardDetectableInEveryView) {
  const Scenario s = Builtin("paper-board");
  EXPECT_GE(s.NumFrames(), 6);
  for (int k = 0; k < s.NumFrames(); ++k) {
    const std::vector<cv::Mat> images = s.RenderFrame(k, 3);
    const std::vector<Eigen::Vector3d> corners = s.BoardCornersInWorld(k);
    ASSERT_EQ(corners.size(), 49u);
    for (size_t c = 0; c < images.size(); ++c) {
      std::vector<cv::Point2f> found;
      const bool ok =
          cv::findChessboardCorners(images[c], cv::Size(7, 7), found,
                                    cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      EXPECT_TRUE(ok) << "pose " << k << " camera " << c;
      if (!ok) continue;
      cv::cornerSubPix(images[c], found, cv::Size(2, 2), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
      // Corner 0 touches the orientation mark's square; OpenCV's quad corners there are
      // pulled by the disc by up to ~3 px (a detector matter, calib refines it), so it
      // gets a looser bound than the other 48.
      double worst = 0, worst_mark = 0;
      for (const cv::Point2f& p : found) {
        double best = 1e9;
        size_t best_j = 0;
        for (size_t j = 0; j < corners.size(); ++j) {
          const Eigen::Vector2d uv = *s.rig.cameras[c].ImgFromWorld(corners[j]);
          const double d = std::hypot(uv.x() - p.x, uv.y() - p.y);
          if (d < best) {
            best = d;
            best_j = j;
          }
        }
        (best_j == 0 ? worst_mark : worst) = std::max(best_j == 0 ? worst_mark : worst, best);
      }
      EXPECT_LT(worst, 0.3) << "pose " << k << " camera " << c;
      EXPECT_LT(worst_mark, 3.5) << "pose " << k << " camera " << c;
    }
  }
}

// The body scenarios: named bodies, and body-occluded-1 takes one of its 4 spheres away
// at a time (0.5 s slots: sphere 0, 1, 2, 3, then none), from the images and the truth.
TEST(ScenarioTest, BodyScenariosNameTheirBodiesAndHideOneMarkerAtATime) {
  for (const char* name : {"body-wand-fast", "drone-crossing-2", "body-occluded-1"}) {
    Result<Scenario> s = BuiltinScenario(name);
    ASSERT_TRUE(s.ok()) << name;
    for (const SphereBody& b : s->bodies) EXPECT_FALSE(b.name.empty()) << name;
  }
  Result<Scenario> s = BuiltinScenario("body-occluded-1");
  ASSERT_TRUE(s.ok());
  const SphereBody& b = s->bodies[0];
  const double slot = b.hide_one_marker_period_s;
  ASSERT_GT(slot, 0);
  for (int k = 0; k < 10; ++k) {
    const double t = (k + 0.5) * slot;
    const int hidden = k % 5 < 4 ? k % 5 : -1;
    EXPECT_EQ(b.HiddenMarkerAt(t), hidden) << t;
    const SimFrame f = s->Frame(static_cast<int>(std::round(t * s->fps)));
    EXPECT_EQ(f.spheres.size(), hidden >= 0 ? 3u : 4u) << t;
    for (const SphereInstance& sp : f.spheres) {
      if (hidden >= 0) {
        EXPECT_NE(sp.marker, b.markers[hidden]);
      }
    }
  }
  // The body pose is the trajectory's position and the spun rotation.
  const SimFrame f = s->Frame(static_cast<int>(std::round(1.0 * s->fps)));
  const double t = s->FrameTime(static_cast<int>(std::round(1.0 * s->fps)));
  const Rigid3d at = b.WorldFromBodyAt(t);
  for (const SphereInstance& sp : f.spheres) {
    for (size_t i = 0; i < b.markers.size(); ++i) {
      if (b.markers[i] == sp.marker) {
        EXPECT_LT((at * b.offsets_mm[i] - sp.center_in_world).norm(), 1e-9);
      }
    }
  }
}

// A throw: the parabola z(t) = z0 + vz t - g t^2 / 2 until the centre reaches the floor,
// then each bounce keeps `restitution` of the vertical and `bounce_friction` of the
// horizontal speed; the ball lies still once a bounce is slower than rest_mm_per_s.
TEST(ScenarioTest, BallisticThrowFallsBouncesAndRests) {
  Trajectory tr;
  tr.type = Trajectory::Type::kBallistic;
  tr.position_mm = Eigen::Vector3d(0, 0, 1000);
  tr.velocity_mm_per_s = Eigen::Vector3d(2000, 0, 4905);  // apex after 0.5 s
  tr.gravity_mm_per_s2 = 9810;
  tr.floor_z_mm = 20;
  tr.restitution = 0.5;
  tr.bounce_friction = 0.8;
  tr.rest_mm_per_s = 300;
  ASSERT_EQ(tr.Validate(), "");
  // Apex: z0 + vz^2 / 2g at t = vz / g.
  EXPECT_NEAR(tr.PositionAt(0.5).z(), 1000 + 4905.0 * 4905.0 / (2 * 9810), 1e-9);
  EXPECT_NEAR(tr.PositionAt(0.5).x(), 1000, 1e-9);
  const std::vector<double> bounces = tr.BounceTimes();
  ASSERT_GE(bounces.size(), 3u);
  const double g = 9810, h = 1000 - 20, vz = 4905;
  const double t1 = (vz + std::sqrt(vz * vz + 2 * g * h)) / g;
  EXPECT_NEAR(bounces[0], t1, 1e-12);
  EXPECT_NEAR(tr.PositionAt(t1).z(), 20, 1e-9);
  // After the first bounce: up at 0.5 of the impact speed, in the air 2 v / g.
  const double v1 = 0.5 * (g * t1 - vz);
  EXPECT_NEAR(bounces[1] - bounces[0], 2 * v1 / g, 1e-9);
  EXPECT_NEAR(tr.PositionAt(t1 + v1 / g).z(), 20 + v1 * v1 / (2 * g), 1e-6);
  EXPECT_NEAR(tr.PositionAt(t1 + v1 / g).x(), 2000 * t1 + 0.8 * 2000 * v1 / g, 1e-6);
  // At rest from the last bounce on, never below the floor on the way.
  const Eigen::Vector3d rest = tr.PositionAt(tr.Duration());
  EXPECT_DOUBLE_EQ(tr.Duration(), bounces.back());
  EXPECT_EQ(tr.PositionAt(tr.Duration() + 5), rest);
  for (double t = 0; t < tr.Duration(); t += 0.001) EXPECT_GE(tr.PositionAt(t).z(), 20 - 1e-9);
  // Nonsense is refused.
  Trajectory bad = tr;
  bad.restitution = 1.0;
  EXPECT_NE(bad.Validate(), "");
  bad = tr;
  bad.position_mm.z() = 0;
  EXPECT_NE(bad.Validate(), "");
}

// ball-far-3 is what it says: six throws, each a marker of its own present for its own
// span, 3 cameras of 1280x720 5-25 m away, 25 fps; its detections scatter about the
// projected centres with the scenario's 2 px and every throw is seen by all cameras.
TEST(ScenarioTest, BallFarThreeSimulatesNoisyDetections) {
  const Scenario s = Builtin("ball-far-3");
  ASSERT_TRUE(s.SimulatesDetections());
  EXPECT_EQ(s.detection_noise_px, 2.0);
  EXPECT_EQ(s.fps, 25);
  ASSERT_EQ(s.rig.cameras.size(), 3u);
  ASSERT_EQ(s.bodies.size(), 6u);
  double min_range = 1e18, max_range = 0, max_speed = 0;
  std::vector<double> du, dv;
  for (int k = 0; k < s.NumFrames(); ++k) {
    const SimFrame frame = s.Frame(k);
    EXPECT_LE(frame.spheres.size(), 1u);  // one ball in the air at a time
    for (const SphereInstance& ball : frame.spheres) {
      max_speed = std::max(max_speed, ball.velocity_mm_per_s.norm());
      for (int c = 0; c < 3; ++c) {
        const Camera& cam = s.rig.cameras[c];
        EXPECT_EQ(cam.width, 1280);
        EXPECT_EQ(cam.height, 720);
        const double range = (ball.center_in_world - cam.CenterInWorld()).norm();
        min_range = std::min(min_range, range);
        max_range = std::max(max_range, range);
        const std::vector<Detection> d = s.SimulateDetections(k, c, 1);
        ASSERT_EQ(d.size(), 1u) << "frame " << k << " camera " << c;
        const Eigen::Vector2d uv = *cam.ImgFromWorld(ball.center_in_world);
        du.push_back(d[0].uv_px.x() - uv.x());
        dv.push_back(d[0].uv_px.y() - uv.y());
      }
    }
  }
  EXPECT_GT(min_range, 4000);
  EXPECT_LT(max_range, 26000);
  EXPECT_GT(max_speed, 9000);
  EXPECT_LT(max_speed, 10500);
  // The scatter's standard deviation within 10 % (over ~1,700 draws per axis).
  for (const std::vector<double>* e : {&du, &dv}) {
    double mean = 0, sq = 0;
    for (double x : *e) mean += x;
    mean /= e->size();
    for (double x : *e) sq += (x - mean) * (x - mean);
    EXPECT_NEAR(std::sqrt(sq / e->size()), 2.0, 0.2);
    EXPECT_NEAR(mean, 0.0, 0.2);
  }
  // Deterministic per (seed, frame, camera); another seed draws other noise.
  EXPECT_EQ(s.SimulateDetections(40, 1, 1)[0].uv_px, s.SimulateDetections(40, 1, 1)[0].uv_px);
  EXPECT_NE(s.SimulateDetections(40, 1, 1)[0].uv_px, s.SimulateDetections(40, 1, 2)[0].uv_px);
  // Written as detections, not images.
  const std::string dir = TempDir("ballfar");
  ASSERT_TRUE(WriteSimulation(s, dir, 30, 1).ok());
  EXPECT_TRUE(std::filesystem::exists(dir + "/detections.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/cam0"));
  std::filesystem::remove_all(dir);
}

TEST(ScenarioTest, YamlThrowsAndPolylinesAndDetections) {
  const std::string yaml = R"(
fps: 50
detections: {noise_px: 1.5}
bodies:
  - radius_mm: 20
    present_s: [0.5, 3]
    trajectory: {type: ballistic, start_mm: [0, 0, 1000], velocity_mm_per_s: [1000, 0, 3000],
                 floor_z_mm: 20, restitution: 0.5}
  - radius_mm: 10
    trajectory: {type: polyline, waypoints_mm: [[0, 0, 0], [100, 0, 0], [100, 100, 0]],
                 speed_mm_per_s: 50}
)";
  Result<Scenario> s = ParseScenarioYaml(yaml, "throw.yaml", "");
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->detection_noise_px, 1.5);
  EXPECT_EQ(s->bodies[0].trajectory.type, Trajectory::Type::kBallistic);
  EXPECT_FALSE(s->bodies[0].PresentAt(0.4));
  EXPECT_TRUE(s->bodies[0].PresentAt(0.5));
  EXPECT_FALSE(s->bodies[0].PresentAt(3.0));
  EXPECT_EQ(s->Frame(0).spheres.size(), 1u);   // t = 0: the polyline only
  EXPECT_EQ(s->Frame(50).spheres.size(), 2u);  // t = 1 s: both
  EXPECT_NEAR((s->bodies[1].trajectory.PositionAt(3.0) - Eigen::Vector3d(100, 50, 0)).norm(), 0,
              1e-9);
  for (const char* bad : {"present_s: [3, 1]", "present_s: 2"}) {
    const std::string y = std::string("bodies:\n  - radius_mm: 5\n    ") + bad +
                          "\n    trajectory: {type: static, position_mm: [0, 0, 0]}\n";
    Result<Scenario> r = ParseScenarioYaml(y, "bad.yaml", "");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("bad.yaml:"), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find("present_s"), std::string::npos) << r.status().message();
  }
  Result<Scenario> r = ParseScenarioYaml(
      "detections: {noise_px: -1}\nbodies:\n  - radius_mm: 5\n    trajectory: {type: static, "
      "position_mm: [0, 0, 0]}\n",
      "neg.yaml", "");
  EXPECT_FALSE(r.ok());
}

}  // namespace
}  // namespace ocelli
