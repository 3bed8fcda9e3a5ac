// The cluster as users run it: `ocelli main` and `ocelli node` as separate processes.
//
// Ground truth for equality: the single-process tracker (RunTracking, what `ocelli track`
// runs) on the same scenario, seed and frames. The cluster runs the same stages on the
// same images and sends doubles bit for bit, so its tracks.csv must match to 1e-9 mm.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "ocelli/app/body_define.h"
#include "ocelli/app/cluster_run.h"
#include "ocelli/app/pipeline_roles.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/io/c3d.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/util/process.h"
#include "ocelli/util/time.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScenario = "builtin:paper-circle-xy-3";
constexpr int64_t kFrames = 40;

bool WaitFor(const std::function<bool()>& cond, double seconds) {
  const int64_t until = MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
  while (MonotonicNs() < until) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return cond();
}

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::trunc);
  out << text;
}

class ClusterProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ocelli_mp_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "keys/allowed");
    main_keys_ = MakeKeys("main");
  }
  void TearDown() override {
    children_.clear();  // SIGKILL + reap whatever still runs
    if (!HasFailure()) fs::remove_all(dir_);
  }

  CurveKeyPair MakeKeys(const std::string& name, bool allow = false) {
    CurveKeyPair k = *GenerateCurveKeyPair();
    EXPECT_TRUE(WriteKeyPair((dir_ / "keys").string(), name, k).ok());
    if (allow)
      fs::copy_file(dir_ / "keys" / (name + ".pub"), dir_ / "keys/allowed" / (name + ".pub"));
    return k;
  }

  // A node config; `key` empty = plaintext.
  std::string NodeConfigFile(int id, const std::string& endpoint, const std::string& cameras,
                             const std::string& key) {
    std::string text = "node_id: " + std::to_string(id) + "\nmain: " + endpoint +
                       "\nsource: sim:" + kScenario + "\ncameras: [" + cameras + "]\n";
    text += key.empty() ? "insecure: true\n"
                        : "key: keys/" + key + ".key\nmain_public_key: keys/main.pub\n";
    const fs::path p = dir_ / ("node" + std::to_string(id) + "_" + key + ".yaml");
    WriteFile(p, text);
    return p.string();
  }

  ChildProcess* StartNode(const std::string& config, const std::string& log,
                          const std::vector<std::string>& prefix = {}) {
    std::vector<std::string> argv = prefix;
    for (const std::string& a :
         {std::string(OCELLI_EXE), std::string("node"), std::string("--config"), config})
      argv.push_back(a);
    Result<ChildProcess> c = ChildProcess::Spawn(argv, (dir_ / log).string());
    EXPECT_TRUE(c.ok());
    children_.push_back(std::move(*c));
    return &children_.back();
  }

  static std::vector<TrackRow> SingleProcessTracks(int64_t frames = kFrames) {
    TrackRunOptions o;
    o.source = std::string("sim:") + kScenario;
    o.max_frames = frames;
    Result<TrackRunResult> r = RunTracking(o);
    EXPECT_TRUE(r.ok()) << r.status().message();
    return r.ok() ? r->tracks : std::vector<TrackRow>{};
  }

  // Same rows, positions and residuals within 1e-9 (the CSV keeps 10 decimals).
  static void ExpectSameTracks(const std::vector<TrackRow>& want, const std::vector<TrackRow>& got,
                               int64_t frames = kFrames) {
    ASSERT_EQ(got.size(), want.size());
    ASSERT_GT(want.size(), static_cast<size_t>(frames));  // several markers tracked
    double worst = 0;
    for (size_t i = 0; i < want.size(); ++i) {
      ASSERT_EQ(got[i].frame, want[i].frame) << "row " << i;
      ASSERT_EQ(got[i].id, want[i].id) << "row " << i;
      ASSERT_EQ(got[i].n_cameras, want[i].n_cameras) << "row " << i;
      EXPECT_NEAR(got[i].time_s, want[i].time_s, 1e-9);
      EXPECT_NEAR(got[i].residual_px, want[i].residual_px, 1e-9);
      worst = std::max(worst, (got[i].p_mm - want[i].p_mm).cwiseAbs().maxCoeff());
    }
    EXPECT_LE(worst, 1e-9) << "largest coordinate difference " << worst << " mm";
  }

  // A node of RunMainChildAndCompare: its id, cameras, key name, log, and which of the
  // main's endpoints it connects to.
  struct NodeSpec {
    int id;
    std::string cameras;
    std::string key;
    std::string log;
    size_t endpoint = 0;
    std::vector<std::string> prefix;  // e.g. `ip netns exec NS`
  };

  // The main as a child process binding `binds` (a `*` port: the system chooses; the
  // main reports what it bound in status.json, which the nodes are then given).
  void RunMainChildAndCompare(const std::vector<std::string>& binds,
                              const std::vector<NodeSpec>& nodes,
                              const std::vector<std::string>& prefix_main) {
    std::string binds_yaml = "[";
    for (size_t i = 0; i < binds.size(); ++i) binds_yaml += (i ? ", " : "") + binds[i];
    binds_yaml += "]";
    std::string node_keys = "{";
    for (const NodeSpec& n : nodes)
      node_keys += (node_keys.size() > 1 ? ", " : "") + std::to_string(n.id) + ": " + n.key;
    node_keys += "}";
    WriteFile(dir_ / "main.yaml", "bind: " + binds_yaml + "\nscenario: " + kScenario +
                                      "\nframes: " + std::to_string(kFrames) +
                                      "\nout: out\nstatus_out: status.json\ndeadline_ms: 5000\n"
                                      "wait_for_cameras: [0, 1, 2, 3]\nkey: keys/main.key\n"
                                      "allowed_keys: keys/allowed\nnode_keys: " +
                                      node_keys + "\ntrigger: {rate_hz: 0, max_in_flight: 4}\n");
    std::vector<std::string> argv = prefix_main;
    for (const char* a : {OCELLI_EXE, "main", "--config"}) argv.push_back(a);
    argv.push_back((dir_ / "main.yaml").string());
    Result<ChildProcess> main = ChildProcess::Spawn(argv, (dir_ / "main.log").string());
    ASSERT_TRUE(main.ok());
    std::vector<std::string> endpoints;
    ASSERT_TRUE(WaitFor(
        [&] {
          std::ifstream in(dir_ / "status.json");
          const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
          if (j.is_discarded() || !j.contains("endpoints")) return false;
          endpoints = j["endpoints"].get<std::vector<std::string>>();
          return endpoints.size() == binds.size();
        },
        30))
        << "the main never reported its endpoints (see " << (dir_ / "main.log") << ")";
    for (const NodeSpec& n : nodes) {
      StartNode(NodeConfigFile(n.id, endpoints.at(n.endpoint), n.cameras, n.key), n.log, n.prefix);
    }
    const std::vector<TrackRow> want = SingleProcessTracks();
    const int rc = main->Wait(120);
    ASSERT_EQ(rc, 0) << "main exit code (see " << (dir_ / "main.log") << ")";
    // The main's SHUTDOWN ends the nodes too (on_main_end: exit, the default): exit code 0
    // within their main timeout, not a loop of registrations to a main that is gone.
    for (size_t i = 0; i < nodes.size(); ++i) {
      EXPECT_EQ(children_.at(i).Wait(5), 0)
          << "node " << nodes[i].id << " (see " << (dir_ / nodes[i].log) << ")";
    }
    Result<std::vector<TrackRow>> got = ReadTracksCsv((dir_ / "out/tracks.csv").string());
    ASSERT_TRUE(got.ok()) << got.status().message();
    std::ifstream st(dir_ / "status.json");
    const nlohmann::json status = nlohmann::json::parse(st);
    EXPECT_EQ(status["assembler"]["complete"], kFrames) << status.dump(2);
    EXPECT_EQ(status["rejected_messages"], 0);
    ExpectSameTracks(want, *got);
  }

  fs::path dir_;
  CurveKeyPair main_keys_;
  std::vector<ChildProcess> children_;
};

TEST_F(ClusterProcesses, TwoNodesGiveTheSingleProcessTracks) {
  MakeKeys("n1", true);
  MakeKeys("n2", true);
  RunMainChildAndCompare({"tcp://127.0.0.1:*"},
                         {{1, "0, 2", "n1", "n1.log"}, {2, "1, 3", "n2", "n2.log"}}, {});
}

TEST_F(ClusterProcesses, FourNodesGiveTheSingleProcessTracks) {
  std::vector<NodeSpec> nodes;
  for (int i = 0; i < 4; ++i) {
    const std::string name = "n" + std::to_string(i + 1);
    MakeKeys(name, true);
    nodes.push_back({i + 1, std::to_string(3 - i), name, name + ".log"});
  }
  RunMainChildAndCompare({"tcp://127.0.0.1:*"}, nodes, {});
}

// kill -9 of the main mid-recording: tracks.csv and tracks.c3d hold every frame set the
// main said was on disk (status.json's tracks_on_disk, written after each flush, at least
// once a second), and are exactly the single-process tracker's rows of those frames.
// Rigid bodies in the cluster: a main whose config names a bodies file writes bodies.csv
// (and bodies_truth.csv), row for row the single-process tracker's on the same scenario.
TEST_F(ClusterProcesses, MainWithBodiesWritesTheSingleProcessBodies) {
  constexpr const char* kBodyScenario = "builtin:drone-crossing-2";
  MakeKeys("n1", true);
  BodyDefineOptions define;
  define.from_scenario = kBodyScenario;
  define.out = (dir_ / "bodies.yaml").string();
  ASSERT_TRUE(DefineBodies(define).ok());
  WriteFile(dir_ / "main.yaml",
            std::string("bind: tcp://127.0.0.1:*\nscenario: ") + kBodyScenario +
                "\nframes: " + std::to_string(kFrames) +
                "\nout: out\nstatus_out: status.json\ndeadline_ms: 5000\n"
                "wait_for_cameras: [0, 1, 2, 3]\nkey: keys/main.key\n"
                "allowed_keys: keys/allowed\nnode_keys: {1: n1}\nbodies: bodies.yaml\n"
                "trigger: {rate_hz: 0, max_in_flight: 4}\n");
  Result<ChildProcess> main =
      ChildProcess::Spawn({OCELLI_EXE, "main", "--config", (dir_ / "main.yaml").string()},
                          (dir_ / "main.log").string());
  ASSERT_TRUE(main.ok());
  std::vector<std::string> endpoints;
  ASSERT_TRUE(WaitFor(
      [&] {
        std::ifstream in(dir_ / "status.json");
        const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        if (j.is_discarded() || !j.contains("endpoints")) return false;
        endpoints = j["endpoints"].get<std::vector<std::string>>();
        return !endpoints.empty();
      },
      30))
      << "see " << (dir_ / "main.log");
  const fs::path node = dir_ / "node_bodies.yaml";
  WriteFile(node,
            "node_id: 1\nmain: " + endpoints[0] + "\nsource: sim:" + kBodyScenario +
                "\ncameras: [0, 1, 2, 3]\nkey: keys/n1.key\nmain_public_key: keys/main.pub\n");
  StartNode(node.string(), "n1.log");
  TrackRunOptions o;
  o.source = std::string("sim:") + kBodyScenario;
  o.max_frames = kFrames;
  o.bodies = define.out;
  Result<TrackRunResult> want = RunTracking(o);
  ASSERT_TRUE(want.ok()) << want.status().message();
  ASSERT_EQ(main->Wait(120), 0) << "see " << (dir_ / "main.log");
  Result<std::vector<BodyRow>> got = ReadBodiesCsv((dir_ / "out/bodies.csv").string());
  ASSERT_TRUE(got.ok()) << got.status().message();
  ASSERT_EQ(got->size(), want->bodies.size());
  ASSERT_EQ(got->size(), 2u * kFrames);
  for (size_t i = 0; i < got->size(); ++i) {
    EXPECT_EQ((*got)[i].frame, want->bodies[i].frame) << i;
    EXPECT_EQ((*got)[i].body, want->bodies[i].body) << i;
    EXPECT_EQ((*got)[i].n_markers, want->bodies[i].n_markers) << i;
    EXPECT_LE(((*got)[i].p_mm - want->bodies[i].p_mm).cwiseAbs().maxCoeff(), 1e-9) << i;
    EXPECT_LE(((*got)[i].q_wxyz - want->bodies[i].q_wxyz).cwiseAbs().maxCoeff(), 1e-9) << i;
  }
  Result<std::vector<BodyRow>> truth = ReadBodiesCsv((dir_ / "out/bodies_truth.csv").string());
  ASSERT_TRUE(truth.ok()) << truth.status().message();
  EXPECT_EQ(truth->size(), 2u * kFrames);
}

TEST_F(ClusterProcesses, KilledMainLeavesTracksUpToItsLastFlush) {
  MakeKeys("n1", true);
  MakeKeys("n2", true);
  Result<SimSetup> setup = LoadSimSetup(kScenario, CameraStageOptions());
  ASSERT_TRUE(setup.ok());
  const int64_t frames = setup->scenario->NumFrames();
  ASSERT_GT(frames, 150);
  WriteFile(dir_ / "main.yaml",
            std::string("bind: tcp://127.0.0.1:*\nscenario: ") + kScenario +
                "\nout: out\nformats: [csv, c3d]\nstatus_out: status.json\ndeadline_ms: 5000\n"
                "wait_for_cameras: [0, 1, 2, 3]\nkey: keys/main.key\n"
                "allowed_keys: keys/allowed\nnode_keys: {1: n1, 2: n2}\n"
                "trigger: {rate_hz: 30, max_in_flight: 4}\n");
  Result<ChildProcess> main =
      ChildProcess::Spawn({OCELLI_EXE, "main", "--config", (dir_ / "main.yaml").string()},
                          (dir_ / "main.log").string());
  ASSERT_TRUE(main.ok());
  auto status = [&] {
    std::ifstream in(dir_ / "status.json");
    return nlohmann::json::parse(in, nullptr, false);
  };
  std::vector<std::string> endpoints;
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json j = status();
        if (j.is_discarded() || !j.contains("endpoints")) return false;
        endpoints = j["endpoints"].get<std::vector<std::string>>();
        return !endpoints.empty();
      },
      30))
      << "see " << (dir_ / "main.log");
  StartNode(NodeConfigFile(1, endpoints[0], "0, 2", "n1"), "n1.log");
  StartNode(NodeConfigFile(2, endpoints[0], "1, 3", "n2"), "n2.log");
  // Three seconds of frame sets on disk, then the kill (the run would go on for seconds).
  int64_t on_disk = -1;
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json j = status();
        if (j.is_discarded() || !j.contains("tracks_on_disk")) return false;
        on_disk = j["tracks_on_disk"]["last_frame"].get<int64_t>();
        return on_disk >= 90;
      },
      60))
      << "see " << (dir_ / "main.log");
  main->Signal(SIGKILL);
  ASSERT_EQ(main->Wait(10), 128 + SIGKILL);
  ASSERT_FALSE(status().value("finished", false));

  Result<std::vector<TrackRow>> csv = ReadTracksCsv((dir_ / "out/tracks.csv").string());
  ASSERT_TRUE(csv.ok()) << csv.status().message();
  ASSERT_FALSE(csv->empty());
  const int64_t csv_last = csv->back().frame;
  EXPECT_GE(csv_last, on_disk);
  std::vector<TrackRow> want;
  for (const TrackRow& r : SingleProcessTracks(csv_last + 1))
    if (r.frame <= csv_last) want.push_back(r);
  ExpectSameTracks(want, *csv, csv_last + 1);

  Result<C3dContents> c3d = ReadC3d((dir_ / "out/tracks.c3d").string());
  ASSERT_TRUE(c3d.ok()) << c3d.status().message();
  int64_t c3d_last = -1;
  for (const TrackRow& r : c3d->rows) c3d_last = std::max(c3d_last, r.frame);
  EXPECT_GE(c3d_last, on_disk);
  size_t compared = 0;
  std::map<std::pair<int64_t, std::string>, const TrackRow*> c3d_rows;
  for (const TrackRow& r : c3d->rows) c3d_rows[{r.frame, c3d->labels.at(r.id)}] = &r;
  for (const TrackRow& r : *csv) {
    if (r.frame > c3d_last) break;
    const auto it = c3d_rows.find({r.frame, "M" + std::to_string(r.id)});
    ASSERT_NE(it, c3d_rows.end()) << "frame " << r.frame << " marker " << r.id;
    // float32 in the C3D: 1e-3 mm is 20 of its ulps at 2 m.
    EXPECT_LE((it->second->p_mm - r.p_mm).cwiseAbs().maxCoeff(), 1e-3) << "frame " << r.frame;
    ++compared;
  }
  EXPECT_EQ(compared, c3d->rows.size());
  std::cout << "killed with frame " << on_disk << " said on disk: tracks.csv to frame " << csv_last
            << ", tracks.c3d to frame " << c3d_last << "\n";
}

// The main in this process (to watch its status closely), nodes as child processes.
TEST_F(ClusterProcesses, KilledNodeIsOfflineTrackingGoesOnRestartedNodeIsBack) {
  Result<SimSetup> setup = LoadSimSetup(kScenario, CameraStageOptions());
  ASSERT_TRUE(setup.ok());
  MainOptions mo;
  mo.bind_endpoints = {"tcp://127.0.0.1:*"};
  mo.insecure = true;
  mo.rate_hz = 30;
  mo.assembler.deadline_ns = 100'000'000;
  mo.offline_after_ms = 400;
  mo.wait_for_cameras = {CameraId(0), CameraId(1), CameraId(2), CameraId(3)};
  std::mutex mutex;
  std::map<int64_t, int> cameras_of;  // sequence -> cameras in the frame set
  std::map<int64_t, int> markers_of;  // sequence -> reconstructed markers
  // sequence -> the set counted a camera of node 2 (received or missing)
  std::map<int64_t, bool> expected_node2;
  Main main(mo, MakeMainStageProcessor(setup->scenario->rig, MainStageOptions()),
            [&](const AssembledSet& s, const TrackedSet& t) {
              std::lock_guard<std::mutex> lock(mutex);
              cameras_of[s.frame_set.sequence] = static_cast<int>(s.frame_set.cameras.size());
              bool node2 = false;
              for (const CameraObservations& o : s.frame_set.cameras)
                node2 |= o.camera_id == CameraId(1) || o.camera_id == CameraId(3);
              for (CameraId c : s.missing) node2 |= c == CameraId(1) || c == CameraId(3);
              expected_node2[s.frame_set.sequence] = node2;
              int seen = 0;
              for (const Marker3d& x : t.markers) seen += x.predicted ? 0 : 1;
              markers_of[s.frame_set.sequence] = seen;
            });
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = main.status().endpoints.at(0);
  StartNode(NodeConfigFile(1, ep, "0, 2", ""), "n1.log");
  ChildProcess* n2 = StartNode(NodeConfigFile(2, ep, "1, 3", ""), "n2.log");
  ASSERT_TRUE(WaitFor([&] { return main.status().frame_sets_processed >= 30; }, 20))
      << ToJson(main.status()).dump(2);
  auto node2 = [&] {
    for (const NodeState& n : main.status().nodes)
      if (n.node_id == NodeId(2)) return n;
    return NodeState();
  };
  ASSERT_TRUE(node2().online);

  n2->Signal(SIGKILL);
  // Offline after offline_after_ms of silence (twice that, plus a heartbeat, on a loaded
  // machine).
  ASSERT_TRUE(
      WaitFor([&] { return !node2().online; }, 2 * (mo.offline_after_ms + mo.heartbeat_ms) * 1e-3));
  // Tracking goes on with cameras 0 and 2: no frame set triggered since waits for or
  // counts node 2's cameras, and node 1's two cameras keep delivering with markers seen.
  // (A set node 1 delivered late on a loaded machine is released without it; that is the
  // assembler's deadline at work, not a failure, so the test waits for 15 complete ones.)
  const int64_t offline_seq = main.status().next_sequence;
  auto complete_since = [&] {
    int n = 0;
    for (auto it = cameras_of.lower_bound(offline_seq); it != cameras_of.end(); ++it)
      n += it->second == 2 ? 1 : 0;
    return n;
  };
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        return complete_since() >= 15;
      },
      20.0))
      << "node 1 delivered too few frame sets after node 2 went offline (see " << (dir_ / "n1.log")
      << ")";
  {
    std::lock_guard<std::mutex> lock(mutex);
    int two_camera_sets = 0, with_markers = 0;
    for (auto it = cameras_of.lower_bound(offline_seq); it != cameras_of.end(); ++it) {
      EXPECT_FALSE(expected_node2[it->first]) << "sequence " << it->first;
      EXPECT_LE(it->second, 2) << "sequence " << it->first;
      if (it->second != 2) continue;
      ++two_camera_sets;
      with_markers += markers_of[it->first] > 0 ? 1 : 0;
    }
    EXPECT_GE(two_camera_sets, 15);
    EXPECT_GE(with_markers, two_camera_sets / 2);
  }

  // The restarted process needs its start-up (scenario, ray tables: seconds on a loaded
  // machine); once registered it is in the frame sets within the assembler's deadline
  // and a few trigger periods, twice that as the margin for a loaded machine.
  const int64_t restart = MonotonicNs();
  StartNode(NodeConfigFile(2, ep, "1, 3", ""), "n2b.log");
  ASSERT_TRUE(WaitFor([&] { return node2().online; }, 30)) << ToJson(main.status()).dump(2);
  const int64_t registered_wall = node2().registered_wall_ns;
  const int64_t seq_back = main.status().next_sequence;
  ASSERT_TRUE(WaitFor(
      [&] {
        std::lock_guard<std::mutex> lock(mutex);
        for (auto it = cameras_of.lower_bound(seq_back); it != cameras_of.end(); ++it)
          if (it->second == 4) return true;
        return false;
      },
      10.0));
  const double back_s = (WallNs() - registered_wall) * 1e-9;
  EXPECT_LT(back_s, 2 * (mo.assembler.deadline_ns * 1e-9 + 3 / mo.rate_hz) + 0.5);
  std::cout << "node 2 back in all frame sets " << (MonotonicNs() - restart) * 1e-9
            << " s after its restart, " << back_s << " s after it registered\n";
  const NodeState n = node2();
  ASSERT_EQ(n.offline_periods.size(), 1u);
  EXPECT_GT(n.offline_periods[0].to_wall_ns, n.offline_periods[0].from_wall_ns);
  EXPECT_GT(n.offline_periods[0].frame_sets_missed, 10);
  // No sequence was skipped: nothing stalled or crashed.
  std::lock_guard<std::mutex> lock(mutex);
  int64_t expect = cameras_of.begin()->first;
  for (const auto& [seq, c] : cameras_of) ASSERT_EQ(seq, expect++);
}

// A node on the allow-list posing as another: "other" is bound to node 3 in the main's
// node_keys and registers as node 1. Refused, said once in the main's log (then counted,
// at most once per 10 s), and the real node 1 registers and tracks. No message shows the
// main's calibration hash.
TEST_F(ClusterProcesses, AKeyOfAnotherNodeIsRefusedAndSaidOnce) {
  MakeKeys("good", true);
  MakeKeys("other", true);
  Result<SimSetup> setup = LoadSimSetup(kScenario, CameraStageOptions());
  ASSERT_TRUE(setup.ok());
  WriteFile(dir_ / "main.yaml",
            std::string("bind: tcp://127.0.0.1:*\nscenario: ") + kScenario +
                "\nstatus_out: status.json\ndeadline_ms: 5000\nwait_for_cameras: [0, 2]\n"
                "key: keys/main.key\nallowed_keys: keys/allowed\nnode_keys: {1: good, 3: other}\n"
                "trigger: {rate_hz: 30, max_in_flight: 4}\n");
  Result<ChildProcess> main =
      ChildProcess::Spawn({OCELLI_EXE, "main", "--config", (dir_ / "main.yaml").string()},
                          (dir_ / "main.log").string());
  ASSERT_TRUE(main.ok());
  auto status = [&] {
    std::ifstream in(dir_ / "status.json");
    return nlohmann::json::parse(in, nullptr, false);
  };
  std::string ep;
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json j = status();
        if (j.is_discarded() || !j.contains("endpoints") || j["endpoints"].empty()) return false;
        ep = j["endpoints"][0].get<std::string>();
        return true;
      },
      30));
  const int64_t start = MonotonicNs();
  StartNode(NodeConfigFile(1, ep, "1, 3", "other"), "posing.log");
  const std::string refusal = "refused registration of node 1: key 'other' belongs to node 3";
  auto count_in_log = [&] {
    std::ifstream in(dir_ / "main.log");
    std::string line;
    int n = 0;
    while (std::getline(in, line)) n += line.find(refusal) != std::string::npos ? 1 : 0;
    return n;
  };
  ASSERT_TRUE(WaitFor([&] { return count_in_log() >= 1; }, 30)) << "see " << (dir_ / "main.log");
  StartNode(NodeConfigFile(1, ep, "0, 2", "good"), "good.log");
  ASSERT_TRUE(WaitFor(
      [&] {
        const nlohmann::json j = status();
        return !j.is_discarded() && j.value("frame_sets_processed", 0) >= 30;
      },
      60))
      << "see " << (dir_ / "main.log");
  const double elapsed_s = (MonotonicNs() - start) * 1e-9;
  const nlohmann::json j = status();
  ASSERT_EQ(j["nodes"].size(), 1u) << j.dump(2);
  EXPECT_EQ(j["nodes"][0]["node_id"], 1);
  EXPECT_EQ(j["nodes"][0]["user"], "good");
  main->Signal(SIGTERM);
  EXPECT_EQ(main->Wait(30), 0);
  // The posing node retried every second; the log said it once per 10 s at most.
  EXPECT_GE(count_in_log(), 1);
  EXPECT_LE(count_in_log(), 1 + static_cast<int>(elapsed_s / 10) + 1) << elapsed_s << " s";
  std::ifstream node_log(dir_ / "posing.log");
  const std::string node_text((std::istreambuf_iterator<char>(node_log)), {});
  EXPECT_NE(node_text.find("belongs to node 3"), std::string::npos) << node_text;
  const std::string hash = RigHash(setup->scenario->rig);
  std::ifstream main_log(dir_ / "main.log");
  const std::string main_text((std::istreambuf_iterator<char>(main_log)), {});
  EXPECT_EQ(main_text.find(hash), std::string::npos);
  EXPECT_EQ(node_text.find(hash), std::string::npos);
}

TEST_F(ClusterProcesses, NodeWithAWrongKeyGetsNothingThrough) {
  MakeKeys("good", true);
  MakeKeys("intruder", false);  // not on the allow-list
  Result<SimSetup> setup = LoadSimSetup(kScenario, CameraStageOptions());
  MainOptions mo;
  mo.bind_endpoints = {"tcp://127.0.0.1:*"};
  mo.keys = main_keys_;
  mo.allowed_nodes = *ReadAllowList((dir_ / "keys/allowed").string());
  mo.rate_hz = 30;
  Main main(mo, MakeMainStageProcessor(setup->scenario->rig, MainStageOptions()));
  ASSERT_TRUE(main.Start().ok());
  const std::string ep = main.status().endpoints.at(0);
  StartNode(NodeConfigFile(2, ep, "1, 3", "intruder"), "intruder.log");
  StartNode(NodeConfigFile(1, ep, "0, 2", "good"), "good.log");
  ASSERT_TRUE(WaitFor(
      [&] { return main.status().frame_sets_processed >= 20 && main.status().refused_keys >= 1; },
      20));
  const MainStatus st = main.status();
  ASSERT_EQ(st.nodes.size(), 1u) << ToJson(st).dump(2);
  EXPECT_EQ(st.nodes[0].node_id, NodeId(1));
  EXPECT_EQ(st.rejected, 0u);
  EXPECT_EQ(st.rejected_unknown_peer, 0u);
  const LatestMarkers latest = main.latest();
  for (CameraId c : latest.cameras) EXPECT_TRUE(c == CameraId(0) || c == CameraId(2));
  // The refusal is logged with the intruder's key.
  const std::string intruder_pub = *ReadPublicKey((dir_ / "keys/intruder.pub").string());
  ASSERT_FALSE(st.recent_refusals.empty());
  EXPECT_NE(st.recent_refusals[0].find(intruder_pub), std::string::npos);
}

// Three network namespaces (main, node a, node b) joined by veth pairs on private
// 10.231.x addresses; CURVE across real (virtual) interfaces. Root only.
class NetnsCluster : public ClusterProcesses {
 protected:
  static int Sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()); }
  void TearDown() override {
    children_.clear();
    for (const std::string& ns : created_) Sh("ip netns del " + ns);
    ClusterProcesses::TearDown();
  }
  std::vector<std::string> created_;
};

TEST_F(NetnsCluster, TwoNodesInOtherNamespacesGiveTheSingleProcessTracks) {
  if (::geteuid() != 0) GTEST_SKIP() << "network namespaces need root; skipped";
  const std::string tag = std::to_string(::getpid() % 100000);
  const std::string m = "oclm" + tag, a = "ocla" + tag, b = "oclb" + tag;
  for (const std::string& ns : {m, a, b}) {
    if (Sh("ip netns add " + ns) != 0) GTEST_SKIP() << "ip netns add not permitted here; skipped";
    created_.push_back(ns);
    ASSERT_EQ(Sh("ip -n " + ns + " link set lo up"), 0);
  }
  // veth pairs: main <-> a on 10.231.1.0/24, main <-> b on 10.231.2.0/24.
  const std::vector<std::tuple<std::string, std::string, std::string>> links = {
      {a, "1", "va" + tag}, {b, "2", "vb" + tag}};
  for (const auto& [ns, net, veth] : links) {
    if (Sh("ip link add " + veth + "m netns " + m + " type veth peer name " + veth + "n netns " +
           ns) != 0) {
      GTEST_SKIP() << "veth links not permitted here; skipped";
    }
    ASSERT_EQ(Sh("ip -n " + m + " addr add 10.231." + net + ".1/24 dev " + veth + "m"), 0);
    ASSERT_EQ(Sh("ip -n " + ns + " addr add 10.231." + net + ".2/24 dev " + veth + "n"), 0);
    ASSERT_EQ(Sh("ip -n " + m + " link set " + veth + "m up"), 0);
    ASSERT_EQ(Sh("ip -n " + ns + " link set " + veth + "n up"), 0);
  }
  MakeKeys("na", true);
  MakeKeys("nb", true);
  RunMainChildAndCompare({"tcp://10.231.1.1:*", "tcp://10.231.2.1:*"},
                         {{1, "0, 2", "na", "na.log", 0, {"/usr/sbin/ip", "netns", "exec", a}},
                          {2, "1, 3", "nb", "nb.log", 1, {"/usr/sbin/ip", "netns", "exec", b}}},
                         {"/usr/sbin/ip", "netns", "exec", m});
}

}  // namespace
}  // namespace ocelli
