// RunMain in one process with a node on a thread (plaintext, loopback): its hooks come
// in order, and on_finished comes only when the run's files are on disk, so a reader
// told "finished" (the control app's run state) finds them; a folder that cannot be
// written reaches on_finished as the run's error.
#include "ocelli/app/cluster_run.h"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "ocelli/app/cluster_config.h"
#include "ocelli/io/csv_tables.h"

namespace ocelli {
namespace {

namespace fs = std::filesystem;

constexpr char kScenario[] = "builtin:paper-circle-xy-3";

std::string FreshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("ocelli_cluster_run_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d.string();
}

MainConfig ShortRun(const std::string& out_dir, int64_t frames) {
  MainConfig c;
  c.scenario = kScenario;
  c.main.bind_endpoints = {"tcp://127.0.0.1:*"};
  c.main.insecure = true;
  c.main.rate_hz = 0;  // as fast as frame sets complete
  c.main.num_frames = frames;
  c.out_dir = out_dir;
  c.status_out = out_dir.empty() ? "" : (fs::path(out_dir) / "status.json").string();
  return c;
}

TEST(RunMain, FinishedComesAfterTheRunsFilesAreOnDisk) {
  const std::string dir = FreshDir("files");
  constexpr int64_t kFrames = 20;
  MainConfig config = ShortRun(dir, kFrames);
  std::atomic<bool> stop{false}, node_stop{false};
  std::thread node;
  std::vector<std::string> order;
  bool files_at_stopping = true;
  bool truth_at_finished = false, tracks_at_finished = false, status_final_at_finished = false;
  MainHooks hooks;
  hooks.on_started = [&](Main& main) {
    order.push_back("started");
    NodeConfig n;
    n.node.node_id = NodeId{1};
    n.node.insecure = true;
    n.node.main_endpoint = main.status().endpoints.front();
    n.source = std::string("sim:") + kScenario;
    n.cameras = {CameraId{0}, CameraId{1}, CameraId{2}, CameraId{3}};
    node = std::thread([n, &node_stop] { EXPECT_TRUE(RunNode(n, node_stop).ok()); });
  };
  hooks.on_stopping = [&] {
    order.push_back("stopping");
    files_at_stopping = fs::exists(fs::path(dir) / "truth.csv");
  };
  hooks.on_finished = [&](const Status& s) {
    order.push_back("finished");
    EXPECT_TRUE(s.ok()) << s.message();
    truth_at_finished = fs::exists(fs::path(dir) / "truth.csv");
    tracks_at_finished = fs::exists(fs::path(dir) / "tracks.csv");
    std::ifstream status(fs::path(dir) / "status.json");
    const nlohmann::json j = nlohmann::json::parse(status, nullptr, false);
    status_final_at_finished = j.is_object() && j.value("finished", false);
  };
  Result<MainRunResult> r = RunMain(config, stop, hooks);
  node_stop = true;
  if (node.joinable()) node.join();
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(order, (std::vector<std::string>{"started", "stopping", "finished"}));
  // The truth is written after the main stops: what the control app must wait for.
  EXPECT_FALSE(files_at_stopping);
  EXPECT_TRUE(truth_at_finished);
  EXPECT_TRUE(tracks_at_finished);
  EXPECT_TRUE(status_final_at_finished);
  // The truth covers the frames run: 3 markers in each of them.
  Result<std::vector<TruthRow>> truth = ReadTruthCsv((fs::path(dir) / "truth.csv").string());
  ASSERT_TRUE(truth.ok()) << truth.status().message();
  EXPECT_EQ(truth->size(), static_cast<size_t>(3 * r->status.next_sequence));
  EXPECT_GE(r->status.frame_sets_processed, static_cast<uint64_t>(kFrames) - 1);
  fs::remove_all(dir);
}

TEST(RunMain, AFolderThatCannotBeWrittenReachesFinishedAsTheError) {
  const std::string blocker = FreshDir("blocked");
  std::ofstream(blocker) << "a file where the out folder should be\n";
  MainConfig config = ShortRun((fs::path(blocker) / "out").string(), 5);
  config.status_out.clear();
  std::atomic<bool> stop{false};
  bool started = false;
  Status finished = Status::Ok();
  int finished_calls = 0;
  MainHooks hooks;
  hooks.on_started = [&](Main&) { started = true; };
  hooks.on_finished = [&](const Status& s) {
    finished = s;
    ++finished_calls;
  };
  Result<MainRunResult> r = RunMain(config, stop, hooks);
  ASSERT_FALSE(r.ok());
  EXPECT_FALSE(started);  // found before any node is triggered
  EXPECT_EQ(finished_calls, 1);
  EXPECT_FALSE(finished.ok());
  EXPECT_EQ(finished.message(), r.status().message());
  EXPECT_NE(finished.message().find("out"), std::string::npos) << finished.message();
  fs::remove(blocker);
}

}  // namespace
}  // namespace ocelli
