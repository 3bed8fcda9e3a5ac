// The tracker settings file: the printed defaults read back to the built-in defaults,
// every printed key is read, and bad input is refused naming file, line and key.
#include "ocelli/app/tracker_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "ocelli/app/cluster_config.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

fs::path Dir() {
  const fs::path d = fs::temp_directory_path() / "ocelli_tracker_config_test";
  fs::create_directories(d);
  return d;
}

std::string Write(const std::string& name, const std::string& text) {
  const fs::path p = Dir() / name;
  std::ofstream(p) << text;
  return p.string();
}

TEST(TrackerConfig, PrintedDefaultsReadBackToTheDefaults) {
  const TrackerOptions defaults;
  const std::string file = Write("defaults.yaml", TrackerConfigYaml(defaults));
  // Start from options that differ from the defaults in every section, so equality means
  // the file set every one of them.
  TrackerOptions read;
  read.camera_threads = 7;
  read.camera.min_radius_px = 9;
  read.camera.blob.auto_k_sigma = 1;
  read.camera.hough.radius_step_px = 3;
  read.camera.tracker.association.d_max = 1;
  read.camera.tracker.motion.measurement_std = 9;
  read.main.tracker.correspondence.c_mm = 1;
  read.main.tracker.reconstruction.max_reprojection_error_px = 9;
  read.main.tracker.motion.process_jerk_std = 1;
  read.main.tracker.max_coast_s = 99;
  ASSERT_TRUE(ReadTrackerConfigFile(file, &read).ok());
  EXPECT_TRUE(read == defaults);
  EXPECT_EQ(TrackerConfigYaml(read), TrackerConfigYaml(defaults));
}

// Every key of the printed file, changed, changes what is read: no printed key is
// ignored. A number is scaled (booleans flipped, names swapped for another valid one).
TEST(TrackerConfig, EveryPrintedKeyIsRead) {
  const TrackerOptions defaults;
  const std::string text = TrackerConfigYaml(defaults);
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const std::regex value(R"(^(\s*)([a-z0-9_]+): (\S+)$)");
  const std::map<std::string, std::string> other_name = {
      {"fast", "hough"},   {"auto", "fixed"},    {"centroid", "ellipse"},
      {"exact", "papers"}, {"seeded", "papers"},
  };
  int keys = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::smatch m;
    if (!std::regex_match(lines[i], m, value)) continue;
    const std::string v = m[3];
    std::string changed;
    if (v == "true" || v == "false") {
      changed = v == "true" ? "false" : "true";
    } else if (m[2] == "center_method") {
      changed = v == "auto" ? "centroid" : "auto";
    } else if (other_name.count(v)) {
      changed = other_name.at(v);
    } else {
      // Doubled (halved below 1, 0 made 1): every range the defaults are in allows it.
      const double x = std::stod(v);
      const bool integer = v.find_first_of(".e") == std::string::npos;
      std::ostringstream os;
      os.precision(17);
      if (x == 0) {
        os << 1;
      } else if (integer) {
        os << static_cast<int64_t>(x) * 2;
      } else {
        os << (x >= 1 ? 2 * x : x / 2);
      }
      changed = os.str();
    }
    std::vector<std::string> edited = lines;
    edited[i] = std::string(m[1]) + std::string(m[2]) + ": " + changed;
    std::string body;
    for (const std::string& l : edited) body += l + "\n";
    TrackerOptions read;
    const Status s = ReadTrackerConfigFile(Write("edited.yaml", body), &read);
    ASSERT_TRUE(s.ok()) << lines[i] << " -> " << changed << ": " << s.message();
    EXPECT_FALSE(read == defaults) << "key not read: " << lines[i];
    ++keys;
  }
  EXPECT_GE(keys, 60);
}

TEST(TrackerConfig, ErrorsNameFileLineAndKey) {
  TrackerOptions o;
  const std::string bad_number = Write("bad_number.yaml", "detection:\n  min_radius_px: -1\n");
  Status s = ReadTrackerConfigFile(bad_number, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), bad_number + ":2: detection.min_radius_px: must be >= 1, got -1");

  const std::string typo = Write("typo.yaml", "tracking_3d:\n  max_coast_frame: 3\n");
  s = ReadTrackerConfigFile(typo, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), typo + ":2: tracking_3d.max_coast_frame: unknown key");

  const std::string name = Write("name.yaml", "tracking_2d:\n  method: greedy\n");
  s = ReadTrackerConfigFile(name, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(name + ":2: tracking_2d.method: 'greedy' is none of"),
            std::string::npos)
      << s.message();

  // Cross-field checks: min over max radius.
  const std::string cross =
      Write("cross.yaml", "detection:\n  min_radius_px: 5\n  max_radius_px: 4\n");
  s = ReadTrackerConfigFile(cross, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(cross + ":1:"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("min_radius_px"), std::string::npos) << s.message();
  // A failed read leaves the options as they were.
  EXPECT_TRUE(o == TrackerOptions());
}

// The cluster's configs take the same settings, inline or as a path.
TEST(TrackerConfig, ClusterConfigsTakeTheTrackerSection) {
  Write("t.yaml", "detection:\n  min_radius_px: 1.25\ntracking_3d:\n  confirm_frames: 3\n");
  const std::string node = Write("node.yaml",
                                 "node_id: 1\nmain: tcp://127.0.0.1:1\ninsecure: true\n"
                                 "source: sim:builtin:paper-circle-xy-3\ntracker: t.yaml\n");
  Result<NodeConfig> n = ReadNodeConfig(node);
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_EQ(n->camera_stage.min_radius_px, 1.25);

  const std::string main =
      Write("main.yaml",
            "bind: tcp://127.0.0.1:1\ninsecure: true\nscenario: builtin:paper-circle-xy-3\n"
            "tracker:\n  tracking_3d:\n    confirm_frames: 3\n");
  Result<MainConfig> m = ReadMainConfig(main);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->main_stage.tracker.confirm_frames, 3);

  const std::string bad =
      Write("bad_main.yaml",
            "bind: tcp://127.0.0.1:1\ninsecure: true\nscenario: builtin:paper-circle-xy-3\n"
            "tracker:\n  tracking_3d:\n    confirm_frames: 0\n");
  m = ReadMainConfig(bad);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().message(),
            bad + ":6: tracker.tracking_3d.confirm_frames: must be >= 1, got 0");
}

// The main takes a bodies file (`bodies:`) and the tracker's bodies section; a refused
// design names the main's config and the bodies file's line.
TEST(TrackerConfig, MainConfigTakesBodiesAndTheirSettings) {
  Write("bodies.yaml",
        "bodies:\n  - name: wand\n    markers_mm: [[0, 0, 0], [120, 0, 0], [40, 60, 0], "
        "[75, -25, 30]]\n");
  const std::string main =
      Write("main_bodies.yaml",
            "bind: tcp://127.0.0.1:1\ninsecure: true\nscenario: builtin:body-wand-fast\n"
            "bodies: bodies.yaml\ntracker:\n  bodies:\n    max_predict_s: 0.5\n");
  Result<MainConfig> m = ReadMainConfig(main);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_EQ(m->main_stage.bodies.size(), 1u);
  EXPECT_EQ(m->main_stage.bodies[0].name, "wand");
  EXPECT_EQ(m->main_stage.body_tracker.max_predict_s, 0.5);

  Write("square.yaml",
        "bodies:\n  - name: sq\n    markers_mm: [[0, 0, 0], [100, 0, 0], [100, 100, 0], "
        "[0, 100, 0]]\n");
  const std::string bad =
      Write("main_square.yaml",
            "bind: tcp://127.0.0.1:1\ninsecure: true\nscenario: builtin:body-wand-fast\n"
            "bodies: square.yaml\n");
  m = ReadMainConfig(bad);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("square.yaml:2"), std::string::npos) << m.status().message();
  EXPECT_NE(m.status().message().find("symmetric"), std::string::npos) << m.status().message();

  TrackerOptions o;
  const std::string few = Write("few.yaml", "bodies:\n  min_markers: 2\n");
  Status s = ReadTrackerConfigFile(few, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bodies.min_markers"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace ocelli
