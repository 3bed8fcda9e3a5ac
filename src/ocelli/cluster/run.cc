#include "ocelli/cluster/run.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "ocelli/camera/rig.h"
#include "ocelli/cluster/pipeline_roles.h"
#include "ocelli/cluster/process.h"
#include "ocelli/pipeline/evaluation.h"
#include "ocelli/pipeline/run_tracking.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

Status WriteJsonFile(const std::string& path, const nlohmann::json& j) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << j.dump(2) << "\n";
    if (!out) return Status::IoError(path + ": cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);  // atomic: readers never see half a file
  if (ec) return Status::IoError(path + ": " + ec.message());
  return Status::Ok();
}

nlohmann::json StatusJson(const MainStatus& s) {
  nlohmann::json j = ToJson(s);
  j["peak_rss_bytes"] = PeakRssBytes();
  j["rss_bytes"] = CurrentRssBytes();
  return j;
}

}  // namespace

Result<MainRunResult> RunMain(const MainConfig& config, const std::atomic<bool>& stop,
                              const MainHooks& hooks) {
  MainOptions options = config.main;
  Rig rig;
  std::shared_ptr<const Scenario> scenario;
  if (!config.scenario.empty()) {
    Result<SimSetup> setup = LoadSimSetup(config.scenario, CameraStageOptions());
    if (!setup.ok()) return setup.status();
    scenario = setup->scenario;
    rig = scenario->rig;
    options.start_time_s = scenario->start_time_s;
    options.frame_period_s = 1.0 / scenario->fps;
    if (options.num_frames == 0 || options.num_frames > scenario->NumFrames()) {
      options.num_frames = scenario->NumFrames();
    }
  } else {
    Result<Rig> r = ReadRig(config.rig_path);
    if (!r.ok()) return r.status();
    rig = *r;
  }
  options.calibration_hash = RigHash(rig);

  MainRunResult result;
  std::mutex mutex;
  Main main(options, MakeMainStageProcessor(rig, config.main_stage),
            [&](const AssembledSet& set, const std::vector<Marker3d>& markers) {
              {
                std::lock_guard<std::mutex> lock(mutex);
                AppendTrackRows(set.frame_set.sequence, set.frame_set.time_s, markers,
                                &result.tracks);
              }
              if (hooks.on_frame) hooks.on_frame(set, markers);
            });
  if (Status s = main.Start(); !s.ok()) return s;
  if (hooks.on_started) hooks.on_started(main);
  Stopwatch wall;
  int64_t next_status = 0;
  while (!stop && !main.Finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!config.status_out.empty() && MonotonicNs() >= next_status) {
      WriteJsonFile(config.status_out, StatusJson(main.status()));
      next_status = MonotonicNs() + 1'000'000'000;
    }
  }
  result.status = main.status();
  if (hooks.on_stopping) hooks.on_stopping();
  main.Stop();
  result.wall_s = wall.ElapsedSeconds();
  result.peak_rss_bytes = PeakRssBytes();
  if (scenario) {
    const int64_t frames = result.status.next_sequence;
    for (int64_t k = 0; k < frames; ++k) {
      const SimFrame f = scenario->Frame(static_cast<int>(k));
      for (const SphereInstance& s : f.spheres)
        result.truth.push_back({k, f.time_s, s.marker.value, s.center_in_world});
    }
  }
  if (!config.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(config.out_dir, ec);
    if (ec) return Status::IoError(config.out_dir + ": " + ec.message());
    if (Status s = WriteTracksCsv(config.out_dir + "/tracks.csv", result.tracks); !s.ok()) return s;
    if (!result.truth.empty()) {
      if (Status s = WriteTruthCsv(config.out_dir + "/truth.csv", result.truth); !s.ok()) return s;
    }
  }
  if (!config.status_out.empty()) {
    nlohmann::json j = StatusJson(result.status);
    j["finished"] = true;
    j["wall_s"] = result.wall_s;
    if (Status s = WriteJsonFile(config.status_out, j); !s.ok()) return s;
  }
  return result;
}

Status RunNode(const NodeConfig& config, const std::atomic<bool>& stop) {
  NodeOptions options = config.node;
  Result<std::unique_ptr<NodeCameras>> cameras = MakeNodeCameras(config, &options.calibration_hash);
  if (!cameras.ok()) return cameras.status();
  Node node(options, std::move(*cameras));
  if (Status s = node.Start(); !s.ok()) return s;
  while (!stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const NodeCounters c = node.counters();
  node.Stop();
  spdlog::info("node {}: {} frames, {} sent, {} send drops, {} trigger drops, peak RSS {:.1f} MB",
               options.node_id.value, c.frames, c.sent, c.send_drops, c.trigger_drops,
               PeakRssBytes() / 1e6);
  return Status::Ok();
}

Result<nlohmann::json> RunDemo(const DemoOptions& o, const std::atomic<bool>& stop,
                               const MainHooks& hooks) {
  Result<SimSetup> setup = LoadSimSetup(o.scenario, CameraStageOptions());
  if (!setup.ok()) return setup.status();
  const Rig& rig = setup->scenario->rig;
  if (o.nodes < 1 || o.nodes > static_cast<int>(rig.cameras.size())) {
    return Status::InvalidArgument("demo: --nodes must be 1.." +
                                   std::to_string(rig.cameras.size()));
  }
  std::string dir = o.out_dir;
  if (dir.empty())
    dir = (fs::temp_directory_path() / ("ocelli-demo-" + std::to_string(::getpid()))).string();
  std::error_code ec;
  fs::create_directories(dir + "/keys/allowed", ec);
  if (ec) return Status::IoError(dir + ": " + ec.message());
  dir = fs::absolute(dir).string();

  // Keys for this run (reused when the folder already has them).
  auto key_pair = [&](const std::string& name) -> Result<CurveKeyPair> {
    const std::string path = dir + "/keys/" + name + ".key";
    if (fs::exists(path)) return ReadKeyPair(path);
    Result<CurveKeyPair> k = GenerateCurveKeyPair();
    if (!k.ok()) return k.status();
    if (Status s = WriteKeyPair(dir + "/keys", name, *k); !s.ok()) return s;
    return k;
  };
  if (!o.insecure) {
    if (auto k = key_pair("main"); !k.ok()) return k.status();
  }
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(o.cluster_port);
  const double fps = setup->scenario->fps;
  int64_t frames = setup->scenario->NumFrames();
  if (o.duration_s > 0)
    frames = std::min<int64_t>(frames, static_cast<int64_t>(o.duration_s * fps));

  std::vector<ChildProcess> children;
  for (int n = 1; n <= o.nodes; ++n) {
    std::string cams;
    for (size_t i = n - 1; i < rig.cameras.size(); i += o.nodes) {
      cams += (cams.empty() ? "" : ", ") + std::to_string(rig.cameras[i].camera_id.value);
    }
    const std::string name = "node" + std::to_string(n);
    std::ofstream cfg(dir + "/" + name + ".yaml", std::ios::trunc);
    cfg << "# written by ocelli demo\nnode_id: " << n << "\nmain: " << endpoint
        << "\nsource: sim:" << o.scenario << "\ncameras: [" << cams
        << "]\nthumbnail_interval_ms: 250\n";
    if (o.insecure) {
      cfg << "insecure: true\n";
    } else {
      Result<CurveKeyPair> k = key_pair(name);
      if (!k.ok()) return k.status();
      fs::copy_file(dir + "/keys/" + name + ".pub", dir + "/keys/allowed/" + name + ".pub",
                    fs::copy_options::overwrite_existing, ec);
      cfg << "key: keys/" << name << ".key\nmain_public_key: keys/main.pub\n";
    }
    cfg.close();
  }
  {
    std::ofstream cfg(dir + "/main.yaml", std::ios::trunc);
    cfg << "# written by ocelli demo\nbind: " << endpoint << "\nscenario: " << o.scenario
        << "\nframes: " << frames << "\nout: .\nstatus_out: status.json\ndeadline_ms: 100\n"
        << "trigger:\n  mode: sequence\n  rate_hz: " << (o.rate_hz > 0 ? o.rate_hz : fps)
        << "\n  max_in_flight: 4\n";
    cfg << "wait_for_cameras: [";
    for (size_t i = 0; i < rig.cameras.size(); ++i)
      cfg << (i ? ", " : "") << rig.cameras[i].camera_id.value;
    cfg << "]\n";
    if (o.insecure) {
      cfg << "insecure: true\n";
    } else {
      cfg << "key: keys/main.key\nallowed_keys: keys/allowed\n";
    }
  }
  Result<MainConfig> main_config = ReadMainConfig(dir + "/main.yaml");
  if (!main_config.ok()) return main_config.status();
  for (int n = 1; n <= o.nodes; ++n) {
    const std::string name = "node" + std::to_string(n);
    Result<ChildProcess> child = ChildProcess::Spawn(
        {o.exe, "node", "--config", dir + "/" + name + ".yaml"}, dir + "/" + name + ".log");
    if (!child.ok()) return child.status();
    children.push_back(std::move(*child));
  }
  Result<MainRunResult> run = RunMain(*main_config, stop, hooks);
  std::vector<int64_t> node_rss;
  for (ChildProcess& c : children) {
    node_rss.push_back(c.PeakRssBytes());
    c.Signal(SIGTERM);
  }
  for (ChildProcess& c : children) {
    if (c.Wait(5) < 0) c.Signal(SIGKILL);
  }
  if (!run.ok()) return run.status();
  nlohmann::json j;
  j["scenario"] = o.scenario;
  j["out_dir"] = dir;
  j["nodes"] = o.nodes;
  j["cameras"] = rig.cameras.size();
  j["security"] = o.insecure ? "plaintext (loopback)" : "CURVE";
  j["frames_triggered"] = run->status.triggers_sent;
  j["frame_sets_processed"] = run->status.frame_sets_processed;
  j["frame_sets_complete"] = run->status.assembler.complete;
  j["frame_sets_incomplete"] = run->status.assembler.incomplete;
  j["wall_s"] = run->wall_s;
  j["framesets_per_s"] = run->wall_s > 0 ? run->status.frame_sets_processed / run->wall_s : 0.0;
  j["latency_p50_ms"] = run->status.latency_p50_ms;
  j["latency_p99_ms"] = run->status.latency_p99_ms;
  j["main_peak_rss_mb"] = run->peak_rss_bytes / 1e6;
  j["node_peak_rss_mb"] = nlohmann::json::array();
  for (int64_t r : node_rss) j["node_peak_rss_mb"].push_back(r / 1e6);
  j["track_rows"] = run->tracks.size();
  if (!run->truth.empty()) {
    const EvaluationSummary e = EvaluateTracks(run->tracks, run->truth);
    j["rmse_mm"] = e.rmse_mm;
    j["max_error_mm"] = e.max_error_mm;
    j["coverage"] = e.coverage;
    j["id_switches"] = e.id_switches;
  }
  return j;
}

}  // namespace ocelli
