#include "ocelli/bench/cluster_benchmark.h"

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "ocelli/app/run_tracking.h"
#include "ocelli/camera/rig.h"
#include "ocelli/cluster/security.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/process.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

// 16 (or n) cameras: the paper rig's intrinsics, azimuths spread and elevations from 30
// to 60 degrees, all 1.2 m from the origin looking at it.
Rig ManyCameraRig(int n) {
  const Rig paper = PaperRig();
  Rig rig;
  const double deg = M_PI / 180;
  for (int i = 0; i < n; ++i) {
    Camera cam = paper.cameras[i % 4];
    cam.camera_id = CameraId(i);
    const double az = (45 + 90 * (i % 4) + 22.5 * (i / 4)) * deg;
    const double el = (30 + 10 * ((i / 4) % 4)) * deg;
    const Eigen::Vector3d eye = 1200.0 * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                                         std::cos(el) * std::sin(az), std::sin(el));
    cam.cam_from_world = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(cam);
  }
  return rig;
}

}  // namespace

namespace {

struct ClusterRun {
  nlohmann::json status;  // the main's status.json at its end
  std::vector<int64_t> main_rss;
  std::vector<int64_t> node_peak_rss;
  std::string error;
};

// One run of a main and its nodes from the configs in `dir` (nodes replay their
// precomputed frames in a loop); `rate_hz` 0 triggers as fast as the frame sets come back.
ClusterRun RunCluster(const fs::path& dir, const ClusterBenchOptions& o, double rate_hz,
                      int64_t frames, bool curve, const std::string& scenario,
                      const std::string& endpoint) {
  ClusterRun run;
  const int nodes = o.nodes;
  const std::string& exe = o.exe;
  // Each node precomputes `o.frames` frames and replays them in a loop, so a run can be
  // longer than what was rendered.
  for (int n = 0; n < nodes; ++n) {
    const std::string name = "node" + std::to_string(n + 1);
    std::ofstream cfg(dir / (name + ".yaml"));
    cfg << "node_id: " << n + 1 << "\nmain: " << endpoint << "\nsource: sim:" << scenario
        << "\ncameras: [";
    for (int c = 0; c < o.cameras_per_node; ++c)
      cfg << (c ? ", " : "") << n * o.cameras_per_node + c;
    cfg << "]\nreplay_frames: " << o.frames << "\nreplay_loop: true\n"
        << "trigger_queue: 64\nsend_queue: 1024\n";
    cfg << (curve ? "key: keys/" + name + ".key\nmain_public_key: keys/main.pub\n"
                  : std::string("insecure: true\n"));
  }
  {
    std::ofstream cfg(dir / "main.yaml");
    cfg << "bind: " << endpoint << "\nscenario: " << scenario << "\nframes: " << frames
        << "\nstatus_out: status.json\ndeadline_ms: 1000\n";
    if (curve) {
      cfg << "key: keys/main.key\nallowed_keys: keys/allowed\nnode_keys: {";
      for (int n = 0; n < nodes; ++n) cfg << (n ? ", " : "") << n + 1 << ": node" << n + 1;
      cfg << "}\n";
    } else {
      cfg << "insecure: true\n";
    }
    cfg << "trigger: {rate_hz: " << rate_hz << ", max_in_flight: 16}\nwait_for_cameras: [";
    for (int c = 0; c < o.nodes * o.cameras_per_node; ++c) cfg << (c ? ", " : "") << c;
    cfg << "]\n";
  }
  fs::remove(dir / "status.json");
  std::vector<ChildProcess> children;
  for (int n = 0; n < nodes; ++n) {
    const std::string name = "node" + std::to_string(n + 1);
    Result<ChildProcess> child =
        ChildProcess::Spawn({exe, "node", "--config", (dir / (name + ".yaml")).string()},
                            (dir / (name + ".log")).string());
    if (!child.ok()) {
      run.error = child.status().message();
      return run;
    }
    children.push_back(std::move(child.value()));
  }
  Result<ChildProcess> main = ChildProcess::Spawn(
      {exe, "main", "--config", (dir / "main.yaml").string()}, (dir / "main.log").string());
  if (!main.ok()) {
    run.error = main.status().message();
    return run;
  }
  // Sample the main's RSS while it runs (is memory flat?), and the nodes' peaks (they
  // exit by themselves when the main ends, before they could be asked afterwards).
  run.node_peak_rss.assign(nodes, -1);
  const int64_t until = MonotonicNs() + 600'000'000'000;
  while (main->running() && MonotonicNs() < until) {
    const int64_t r = MemoryOf(main->pid()).rss_bytes;
    if (r > 0) run.main_rss.push_back(r);
    for (int n = 0; n < nodes; ++n) {
      run.node_peak_rss[n] = std::max(run.node_peak_rss[n], children[n].PeakRssBytes());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (ChildProcess& n : children) n.Signal(SIGTERM);
  for (ChildProcess& n : children) n.Wait(5);
  const int rc = main->Wait(5);
  std::ifstream st(dir / "status.json");
  try {
    run.status = nlohmann::json::parse(st);
  } catch (const std::exception& e) {
    run.error =
        std::string("main status unreadable (exit ") + std::to_string(rc) + "): " + e.what();
  }
  return run;
}

}  // namespace

nlohmann::json RunClusterBenchmark(const ClusterBenchOptions& in) {
  ClusterBenchOptions o = in;
  if (o.quick) {
    o.cameras_per_node = 1;
    o.frames = 60;
  }
  const int n_cameras = o.nodes * o.cameras_per_node;
  nlohmann::json j;
  const fs::path dir =
      fs::temp_directory_path() / ("ocelli-bench-cluster-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "keys/allowed");
  std::string scenario = "builtin:paper-circle-xy-3";
  if (n_cameras != 4) {
    if (Status s = WriteRig((dir / "rig.yaml").string(), ManyCameraRig(n_cameras)); !s.ok()) {
      return {{"error", s.message()}};
    }
    std::ofstream sc(dir / "scenario.yaml");
    sc << "base: builtin:paper-circle-xy-3\nrig: rig.yaml\n";
    scenario = (dir / "scenario.yaml").string();
  }
  auto keys = [&](const std::string& name) {
    CurveKeyPair k = *GenerateCurveKeyPair();
    if (Status s = WriteKeyPair((dir / "keys").string(), name, k); !s.ok()) {
      throw std::runtime_error("cluster bench: " + s.message());
    }
  };
  keys("main");
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(7400 + ::getpid() % 500);
  for (int n = 0; n < o.nodes; ++n) {
    const std::string name = "node" + std::to_string(n + 1);
    keys(name);
    fs::copy_file(dir / "keys" / (name + ".pub"), dir / "keys/allowed" / (name + ".pub"));
  }
  j["nodes"] = o.nodes;
  j["cameras"] = n_cameras;
  j["security"] = "CURVE";

  // Throughput: triggered as fast as the frame sets come back (16 in flight).
  // (The main triggers at most the scenario's frames: paper-circle-xy-3 has 3,770.)
  const int64_t throughput_frames = o.quick ? o.frames : 5 * o.frames;
  ClusterRun full = RunCluster(dir, o, 0, throughput_frames, true, scenario, ep);
  if (!full.error.empty()) return {{"error", full.error}, {"dir", dir.string()}};
  const nlohmann::json& status = full.status;
  const double span_s = (status["last_output_wall_ns"].get<int64_t>() -
                         status["first_trigger_wall_ns"].get<int64_t>()) *
                        1e-9;
  const int64_t processed = status["frame_sets_processed"].get<int64_t>();
  j["frames"] = throughput_frames;
  j["cluster_framesets_per_s"] = span_s > 0 ? processed / span_s : 0.0;
  j["cluster_frame_sets_processed"] = processed;
  j["cluster_frame_sets_complete"] = status["assembler"]["complete"];
  // At full rate a frame set waits behind the others in flight: this is queueing, not the
  // path's own latency (that is the 1 kHz run's).
  j["cluster_latency_p50_ms"] = status["latency_p50_ms"];
  j["cluster_latency_p99_ms"] = status["latency_p99_ms"];
  j["main_peak_rss_mb"] = status["peak_rss_bytes"].get<int64_t>() / 1e6;
  if (!full.main_rss.empty()) {
    j["main_rss_mb_at_10pct"] = full.main_rss[full.main_rss.size() / 10] / 1e6;
    j["main_rss_mb_at_end"] = full.main_rss.back() / 1e6;
  }
  j["node_peak_rss_mb"] = nlohmann::json::array();
  for (int64_t r : full.node_peak_rss) j["node_peak_rss_mb"].push_back(r / 1e6);

  // Latency at a steady 1,000 frame sets/s (node send of the set's last camera -> 3-D out).
  if (!o.quick) {
    const double rate = 1000;
    j["steady_rate_hz"] = rate;
    // The same without CURVE, the baseline of what encryption adds.
    for (const bool curve : {true, false}) {
      const std::string key = curve ? "steady_" : "steady_plain_";
      ClusterRun steady = RunCluster(dir, o, rate, 3 * o.frames, curve, scenario, ep);
      if (!steady.error.empty()) {
        j[key + "error"] = steady.error;
        continue;
      }
      j[key + "frame_sets_processed"] = steady.status["frame_sets_processed"];
      j[key + "frame_sets_complete"] = steady.status["assembler"]["complete"];
      j[key + "latency_p50_ms"] = steady.status["latency_p50_ms"];
      j[key + "latency_p99_ms"] = steady.status["latency_p99_ms"];
    }
    if (j.contains("steady_latency_p50_ms") && j.contains("steady_plain_latency_p50_ms")) {
      j["curve_adds_p50_ms"] =
          j["steady_latency_p50_ms"].get<double>() - j["steady_plain_latency_p50_ms"].get<double>();
      j["curve_adds_p99_ms"] =
          j["steady_latency_p99_ms"].get<double>() - j["steady_plain_latency_p99_ms"].get<double>();
    }
  }

  // Same run, single process: the same stages over the same scenario and frames.
  TrackRunOptions t;
  t.source = "sim:" + scenario;
  t.max_frames = o.frames;
  Result<TrackRunResult> single = RunTracking(t);
  if (single.ok()) {
    j["single_process_framesets_per_s"] = single->summary["framesets_per_s"];
    const double main_ms = single->summary["main_stage_ms_mean"].get<double>();
    j["single_process_main_stage_ms_mean"] = main_ms;
    j["single_process_main_stage_framesets_per_s"] = main_ms > 0 ? 1e3 / main_ms : 0.0;
    j["single_process_camera_stage_ms_mean"] = single->summary["camera_stage_ms_mean"];
  } else {
    j["single_process_error"] = single.status().message();
  }
  j["goal_cluster_framesets_per_s"] = 8000;
  j["goal_steady_latency_p99_ms"] = 2;
  j["goal_node_rss_mb"] = 100;
  j["goal_main_rss_mb"] = 200;
  if (!std::getenv("OCELLI_BENCH_KEEP")) fs::remove_all(dir);
  return j;
}

}  // namespace ocelli
