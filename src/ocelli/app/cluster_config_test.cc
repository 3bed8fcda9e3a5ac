// Node configs for the sources beyond the simulator: recorded frames (dir:, video:) and
// live cameras (aravis), read from YAML and turned into the node's cameras.
#include "ocelli/app/cluster_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "ocelli/app/pipeline_roles.h"
#include "ocelli/camera/rig.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

fs::path WriteConfig(const fs::path& dir, const std::string& name, const std::string& body) {
  const fs::path p = dir / name;
  std::ofstream(p) << "node_id: 1\nmain: tcp://127.0.0.1:1\ninsecure: true\n" << body;
  return p;
}

// Ground truth: the simulator node on the same scenario and seed. The frames it renders
// were written losslessly to PNG, so a dir: node reading them must send the very same
// observations.
TEST(NodeConfig, DirNodeSendsWhatTheSimulatorNodeSends) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_dir";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto scenario = LoadScenario("builtin:paper-circle-xy-3");
  ASSERT_TRUE(scenario.ok());
  ASSERT_TRUE(WriteSimulation(*scenario, (dir / "frames").string(), 3, 5).ok());
  auto sim_cfg = ReadNodeConfig(
      WriteConfig(dir, "sim.yaml",
                  "source: sim:builtin:paper-circle-xy-3\ncameras: [0, 2]\nseed: 5\n")
          .string());
  ASSERT_TRUE(sim_cfg.ok()) << sim_cfg.status().message();
  auto dir_cfg = ReadNodeConfig(
      WriteConfig(dir, "dir.yaml", "source: dir:frames\ncameras: [0, 2]\n").string());
  ASSERT_TRUE(dir_cfg.ok()) << dir_cfg.status().message();
  EXPECT_EQ(dir_cfg->source, "dir:" + (dir / "frames").string());  // relative to the file
  std::string sim_hash, dir_hash;
  auto sim = MakeNodeCameras(*sim_cfg, &sim_hash);
  auto rec = MakeNodeCameras(*dir_cfg, &dir_hash);
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  ASSERT_TRUE(rec.ok()) << rec.status().message();
  // The node announces the calibration of the file it read: what a main reading the same
  // file checks it against.
  auto rig = ReadRig((dir / "frames" / "rig.yaml").string());
  ASSERT_TRUE(rig.ok());
  EXPECT_EQ(dir_hash, RigHash(*rig));
  EXPECT_EQ((*rec)->num_frames(), 3);
  for (int64_t k = 0; k < 3; ++k) {
    const NodeCameras::Output a = (*sim)->Process(k, k / 30.0, false);
    const NodeCameras::Output b = (*rec)->Process(k, k / 30.0, false);
    ASSERT_EQ(a.observations.size(), 2u);
    ASSERT_EQ(b.observations.size(), 2u);
    for (size_t c = 0; c < 2; ++c) {
      const auto& oa = a.observations[c].observations.observations;
      const auto& ob = b.observations[c].observations.observations;
      EXPECT_EQ(a.observations[c].observations.camera_id, b.observations[c].observations.camera_id);
      ASSERT_EQ(oa.size(), ob.size());
      EXPECT_EQ(oa.size(), 3u);
      for (size_t i = 0; i < oa.size(); ++i) EXPECT_EQ(oa[i].uv_px, ob[i].uv_px);
    }
  }
}

// Ground truth: the simulator node itself. A looping replay gives trigger k the
// observations of frame k mod n, stamped with k's sequence and time, without end.
TEST(NodeConfig, LoopingReplayRepeatsTheRenderedFramesWithoutEnd) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_replay";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string source = "source: sim:builtin:paper-circle-xy-3\ncameras: [1]\n";
  auto sim_cfg = ReadNodeConfig(WriteConfig(dir, "sim.yaml", source).string());
  auto loop_cfg = ReadNodeConfig(
      WriteConfig(dir, "loop.yaml", source + "replay_frames: 4\nreplay_loop: true\n").string());
  ASSERT_TRUE(sim_cfg.ok()) << sim_cfg.status().message();
  ASSERT_TRUE(loop_cfg.ok()) << loop_cfg.status().message();
  EXPECT_TRUE(loop_cfg->replay_loop);
  auto sim = MakeNodeCameras(*sim_cfg, nullptr);
  auto loop = MakeNodeCameras(*loop_cfg, nullptr);
  ASSERT_TRUE(sim.ok() && loop.ok());
  EXPECT_EQ((*loop)->num_frames(), -1);
  // The first 4 frames as the simulator node sends them (in order: its 2-D tracker
  // needs time to go forward), which is how the replay rendered them.
  std::vector<NodeCameras::Output> rendered;
  for (int64_t k = 0; k < 4; ++k) rendered.push_back((*sim)->Process(k, 0, false));
  for (int64_t k : {0, 3, 4, 9, 1001}) {
    const double t = k / 120.0;
    const NodeCameras::Output& a = rendered[k % 4];
    const NodeCameras::Output b = (*loop)->Process(k, t, false);
    ASSERT_EQ(a.observations.size(), 1u);
    ASSERT_EQ(b.observations.size(), 1u);
    const CameraObservations& oa = a.observations[0].observations;
    const CameraObservations& ob = b.observations[0].observations;
    EXPECT_EQ(ob.sequence, k);
    EXPECT_EQ(b.observations[0].time_s, t);
    EXPECT_EQ(ob.timestamp_ns, static_cast<int64_t>(std::llround(t * 1e9)));
    ASSERT_EQ(oa.observations.size(), ob.observations.size());
    for (size_t i = 0; i < oa.observations.size(); ++i)
      EXPECT_EQ(oa.observations[i].uv_px, ob.observations[i].uv_px) << "trigger " << k;
  }
  // Without replay_loop the replay ends with its frames.
  auto once_cfg =
      ReadNodeConfig(WriteConfig(dir, "once.yaml", source + "replay_frames: 4\n").string());
  ASSERT_TRUE(once_cfg.ok());
  auto once = MakeNodeCameras(*once_cfg, nullptr);
  ASSERT_TRUE(once.ok());
  EXPECT_EQ((*once)->num_frames(), 4);
  EXPECT_TRUE((*once)->Process(4, 4 / 120.0, false).observations.empty());
}

// A frame of another size than the rig's (an image replaced in the folder) once ended in
// the camera stage's internal check and killed the camera's stream: now that camera is
// not visible for that trigger, and the next frame is processed again.
TEST(NodeConfig, AFrameOfAnotherSizeIsSkippedAndTheStreamGoesOn) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_size";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto scenario = LoadScenario("builtin:paper-circle-xy-3");
  ASSERT_TRUE(scenario.ok());
  ASSERT_TRUE(WriteSimulation(*scenario, (dir / "frames").string(), 3, 5).ok());
  ASSERT_TRUE(cv::imwrite((dir / "frames/cam0/000001.png").string(),
                          cv::Mat(100, 120, CV_8UC1, cv::Scalar(0))));
  auto cfg = ReadNodeConfig(
      WriteConfig(dir, "dir.yaml", "source: dir:frames\ncameras: [0, 2]\n").string());
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  std::string hash;
  auto cams = MakeNodeCameras(*cfg, &hash);
  ASSERT_TRUE(cams.ok()) << cams.status().message();
  const std::vector<size_t> want = {2, 1, 2};  // frame 1: camera 2 only
  for (int64_t k = 0; k < 3; ++k) {
    const NodeCameras::Output out = (*cams)->Process(k, k / 30.0, false);
    ASSERT_EQ(out.observations.size(), want[k]) << "frame " << k;
    if (k == 1) {
      EXPECT_EQ(out.observations[0].observations.camera_id, CameraId(2));
    }
  }
  fs::remove_all(dir);
}

TEST(NodeConfig, AravisNodeOpensItsCameras) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_aravis";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto scenario = LoadScenario("builtin:paper-circle-xy-3");
  ASSERT_TRUE(scenario.ok());
  ASSERT_TRUE(WriteSimulation(*scenario, (dir / "frames").string(), 1, 5).ok());
  auto cfg = ReadNodeConfig(WriteConfig(dir, "live.yaml",
                                        "source: aravis\ncameras: [1]\nrig: frames/rig.yaml\n"
                                        "aravis:\n  devices: [Fake_1]\n  fake_interface: true\n"
                                        "  width: 640\n  height: 480\n  timeout_ms: 2000\n")
                                .string());
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  ASSERT_EQ(cfg->aravis.cameras.size(), 1u);
  EXPECT_EQ(cfg->aravis.cameras[0].camera_id, CameraId(1));
  auto cams = MakeNodeCameras(*cfg, nullptr);
  ASSERT_TRUE(cams.ok()) << cams.status().message();
  EXPECT_EQ((*cams)->num_frames(), -1);
  const NodeCameras::Output out = (*cams)->Process(0, 0.0, true);
  ASSERT_EQ(out.observations.size(), 1u);  // the fake camera's frame went through detection
  EXPECT_EQ(out.observations[0].observations.camera_id, CameraId(1));
}

// A main's CONTROL parameters reach the detection of every camera between frames, and
// what is refused is said. Truth: the scenario's spheres image at about 10 px radius, so
// a minimum radius of 30 px leaves none and 2 px all three.
TEST(NodeConfig, ControlParametersApplyBetweenFramesAndRefusalsAreNamed) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_control";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto scenario = LoadScenario("builtin:paper-circle-xy-3");
  ASSERT_TRUE(scenario.ok());
  ASSERT_TRUE(WriteSimulation(*scenario, (dir / "frames").string(), 4, 5).ok());
  auto cfg =
      ReadNodeConfig(WriteConfig(dir, "n.yaml", "source: dir:frames\ncameras: [0, 1]\n").string());
  ASSERT_TRUE(cfg.ok()) << cfg.status().message();
  auto cams = MakeNodeCameras(*cfg, nullptr);
  ASSERT_TRUE(cams.ok()) << cams.status().message();
  auto count = [&](int64_t k) {
    size_t n = 0;
    for (const auto& m : (*cams)->Process(k, k / 30.0, false).observations)
      n += m.observations.observations.size();
    return n;
  };
  EXPECT_EQ(count(0), 6u);
  std::vector<std::string> refused = (*cams)->ApplyControl(
      {{"camera_stage.min_radius_px", "30"}, {"camera_stage.max_radius_px", "60"}}, {});
  EXPECT_TRUE(refused.empty()) << refused.front();
  EXPECT_EQ(count(1), 0u);
  // A bad value, an unknown key, an impossible range: named, and the rest is kept.
  refused = (*cams)->ApplyControl(
      {{"camera_stage.min_radius_px", "ten"}, {"camera_stage.colour", "red"}}, {});
  ASSERT_EQ(refused.size(), 2u);
  EXPECT_NE(refused[0].find("camera_stage.colour"), std::string::npos) << refused[0];
  EXPECT_NE(refused[1].find("'ten' is not a number"), std::string::npos) << refused[1];
  refused = (*cams)->ApplyControl({{"camera_stage.min_radius_px", "70"}}, {});
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_NE(refused[0].find("previous ones kept"), std::string::npos) << refused[0];
  EXPECT_EQ(count(2), 0u);  // still 30..60
  refused = (*cams)->ApplyControl(
      {{"camera_stage.min_radius_px", "2"}, {"camera_stage.detector", "hough"}}, {});
  EXPECT_TRUE(refused.empty()) << refused.front();
  EXPECT_EQ(count(3), 6u);
  // Recorded frames have no exposure to change.
  CameraSettings exposure;
  exposure.camera_id = CameraId(0);
  exposure.exposure_us = 500;
  refused = (*cams)->ApplyControl({}, {exposure});
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_NE(refused[0].find("camera 0 has no acquisition settings"), std::string::npos)
      << refused[0];
}

TEST(NodeConfig, SourceErrorsNameFileAndKey) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_node_config_bad";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto bad = ReadNodeConfig(WriteConfig(dir, "a.yaml",
                                        "source: aravis\ncameras: [1, 2]\nrig: r.yaml\n"
                                        "aravis:\n  devices: [Fake_1]\n")
                                .string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("a.yaml: aravis.devices"), std::string::npos)
      << bad.status().message();
  auto norig = ReadNodeConfig(
      WriteConfig(dir, "b.yaml", "source: aravis\ncameras: [1]\naravis:\n  devices: [x]\n")
          .string());
  ASSERT_FALSE(norig.ok());
  EXPECT_NE(norig.status().message().find("rig"), std::string::npos);
  auto unknown =
      ReadNodeConfig(WriteConfig(dir, "c.yaml", "source: tape:foo\ncameras: [1]\n").string());
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("tape:foo"), std::string::npos);
  auto missing =
      ReadNodeConfig(WriteConfig(dir, "d.yaml", "source: dir:nowhere\ncameras: [1]\n").string());
  ASSERT_TRUE(missing.ok());
  auto cams = MakeNodeCameras(*missing, nullptr);
  ASSERT_FALSE(cams.ok());
  EXPECT_NE(cams.status().message().find("nowhere"), std::string::npos) << cams.status().message();
}

}  // namespace
}  // namespace ocelli

namespace ocelli {
namespace {

// The stream section: CURVE by default as the cluster (the main's key, an allow-list of
// its own), plaintext only when asked and only on loopback; every mistake names the key.
// The input the fuzzer found, as it was: an error, not an exception.
TEST(MainConfig, FuzzerFoundStreamScalarIsAnError) {
  const std::string path = std::string(OCELLI_TEST_DATA_DIR) +
                           "/fuzz-regressions/cluster_config/stream-not-a-mapping.yaml";
  auto r = ReadMainConfig(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(path + ":"), std::string::npos) << r.status().message();
}

TEST(MainConfig, StreamSectionIsReadAndItsMistakesNamed) {
  const fs::path dir = fs::temp_directory_path() / "ocelli_main_config_stream";
  fs::remove_all(dir);
  fs::create_directories(dir / "subscribers");
  auto main_keys = GenerateCurveKeyPair();
  auto viewer = GenerateCurveKeyPair();
  ASSERT_TRUE(main_keys.ok() && viewer.ok());
  ASSERT_TRUE(WriteKeyPair((dir / "keys").string(), "main", *main_keys).ok());
  ASSERT_TRUE(WriteKeyPair((dir / "allowed").string(), "node1", *viewer).ok());
  fs::remove(dir / "allowed/node1.key");
  ASSERT_TRUE(WriteKeyPair((dir / "subscribers").string(), "viewer", *viewer).ok());
  fs::remove(dir / "subscribers/viewer.key");
  const std::string head =
      "bind: tcp://127.0.0.1:7100\nscenario: builtin:paper-circle-xy-3\nkey: keys/main.key\n"
      "allowed_keys: allowed\n";
  auto read = [&](const std::string& body) {
    std::ofstream(dir / "main.yaml", std::ios::trunc) << head << body;
    return ReadMainConfig((dir / "main.yaml").string());
  };
  auto ok = read(
      "stream:\n  protobuf: tcp://0.0.0.0:7201\n  json: tcp://0.0.0.0:7202\n  osc: "
      "10.0.0.5:9000\n  allowed_keys: subscribers\n  queue_frames: 32\n");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->stream.protobuf_endpoint, "tcp://0.0.0.0:7201");
  EXPECT_EQ(ok->stream.json_endpoint, "tcp://0.0.0.0:7202");
  EXPECT_EQ(ok->stream.osc_target, "10.0.0.5:9000");
  EXPECT_FALSE(ok->stream.insecure);
  EXPECT_EQ(ok->stream.keys.public_z85, main_keys->public_z85);
  ASSERT_EQ(ok->stream.allowed_subscribers.size(), 1u);
  EXPECT_EQ(ok->stream.allowed_subscribers[0].public_z85, viewer->public_z85);
  EXPECT_EQ(ok->stream.queue_frames, 32u);
  auto none = read("");
  ASSERT_TRUE(none.ok()) << none.status().message();
  EXPECT_FALSE(none->stream.enabled());

  auto expect_error = [&](const std::string& body, const std::string& says) {
    auto r = read(body);
    ASSERT_FALSE(r.ok()) << body;
    EXPECT_NE(r.status().message().find(says), std::string::npos) << r.status().message();
  };
  expect_error("stream:\n  protobuf: tcp://0.0.0.0:7201\n", "stream.allowed_keys");
  expect_error("stream:\n  protobuf: tcp://0.0.0.0:7201\n  insecure: true\n", "loopback");
  expect_error("stream:\n  osc: nowhere\n", "HOST:PORT");
  expect_error("stream:\n  protbuf: tcp://127.0.0.1:7201\n", "protbuf");
  // Found by fuzz/cluster_config_fuzzer: a section given as a scalar or a list made
  // yaml-cpp throw BadSubscript out of the reader (the command ended on std::terminate).
  expect_error("stream: on\n", "main.yaml:5: stream: expected a mapping");
  expect_error("stream: [tcp://127.0.0.1:7201]\n", "main.yaml:5: stream: expected a mapping");
  expect_error("stream:\n  json: tcp://127.0.0.1:7202\n  insecure: true\n  queue_frames: 0\n",
               "stream.queue_frames");
  auto loopback = read("stream:\n  json: tcp://127.0.0.1:7202\n  insecure: true\n");
  ASSERT_TRUE(loopback.ok()) << loopback.status().message();
  EXPECT_TRUE(loopback->stream.insecure);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ocelli
