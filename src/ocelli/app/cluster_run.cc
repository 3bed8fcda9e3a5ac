#include "ocelli/app/cluster_run.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "ocelli/app/body_define.h"
#include "ocelli/app/pipeline_roles.h"
#include "ocelli/app/run_outputs.h"
#include "ocelli/app/run_tracking.h"
#include "ocelli/app/tracker_config.h"
#include "ocelli/camera/rig.h"
#include "ocelli/io/body_files.h"
#include "ocelli/pipeline/evaluation.h"
#include "ocelli/util/atomic_file.h"
#include "ocelli/util/process.h"
#include "ocelli/util/time.h"

namespace ocelli {

namespace fs = std::filesystem;

namespace {

Status WriteJsonFile(const std::string& path, const nlohmann::json& j) {
  return WriteTextFileAtomically(path, j.dump(2) + "\n");  // readers never see half a file
}

nlohmann::json StatusJson(const MainStatus& s) {
  nlohmann::json j = ToJson(s);
  j["peak_rss_bytes"] = PeakRssBytes();
  j["rss_bytes"] = CurrentRssBytes();
  return j;
}

}  // namespace

std::string StatusLine(const MainStatus& s, const LatestMarkers& latest, double elapsed_s,
                       int expected_nodes) {
  int tracked = 0;
  for (const Marker3d& m : latest.markers) tracked += m.predicted ? 0 : 1;
  int online = 0;
  for (const NodeState& n : s.nodes) online += n.online ? 1 : 0;
  const size_t nodes = std::max<size_t>(s.nodes.size(), std::max(0, expected_nodes));
  char line[256];
  if (s.triggers_sent == 0) {
    std::snprintf(line, sizeof(line), "%7.1f s  waiting for the nodes: %d/%zu online", elapsed_s,
                  online, nodes);
    return line;
  }
  std::snprintf(line, sizeof(line),
                "%7.1f s  %6.1f frame sets/s  %3d markers  nodes %d/%zu online  "
                "latency p50 %.2f ms p99 %.2f ms  (%llu frame sets, %llu incomplete)",
                elapsed_s, s.fps, tracked, online, nodes, s.latency_p50_ms, s.latency_p99_ms,
                static_cast<unsigned long long>(s.frame_sets_processed),
                static_cast<unsigned long long>(s.assembler.incomplete));
  return line;
}

namespace {

Result<MainRunResult> RunMainAndWrite(const MainConfig& config, const std::atomic<bool>& stop,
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
  // The outputs before anything runs: a folder that cannot be written is found now, not
  // after the recording. The tracks go on disk as they come (a crash of the main loses
  // at most the last flush interval).
  std::unique_ptr<TrackFileWriter> out;
  if (!config.out_dir.empty()) {
    Result<std::unique_ptr<TrackFileWriter>> w =
        OpenRunOutputs(config.out_dir, config.formats, 1.0 / options.frame_period_s, config.force);
    if (!w.ok()) return w.status();
    out = std::move(*w);
  }
  std::unique_ptr<BodyFileWriter> body_out;  // with bodies: out_dir/bodies.csv
  if (out && !config.main_stage.bodies.empty()) {
    Result<std::unique_ptr<BodyFileWriter>> b =
        BodyFileWriter::Open((std::filesystem::path(config.out_dir) / "bodies.csv").string());
    if (!b.ok()) {
      out->Remove();
      return b.status();
    }
    body_out = std::move(*b);
  }
  // The live stream binds before the main does: a port in use is found before any node
  // is triggered.
  std::unique_ptr<LiveStream> stream;
  if (config.stream.enabled()) {
    Result<std::unique_ptr<LiveStream>> s = LiveStream::Start(config.stream);
    if (!s.ok()) {
      if (out) out->Remove();
      if (body_out) body_out->Remove();
      return s.status();
    }
    stream = std::move(*s);
    for (const std::string& e : stream->endpoints()) spdlog::info("main: streaming on {}", e);
  }
  std::mutex mutex;
  Main main(options, MakeMainStageProcessor(rig, config.main_stage),
            [&](const AssembledSet& set, const TrackedSet& tracked) {
              std::vector<TrackRow> rows;
              AppendTrackRows(set.frame_set.sequence, set.frame_set.time_s, tracked.markers, &rows);
              if (body_out) {
                std::vector<BodyRow> body_rows;
                AppendBodyRows(set.frame_set.sequence, set.frame_set.time_s, tracked.bodies,
                               &body_rows);
                body_out->Append(body_rows);
              }
              {
                std::lock_guard<std::mutex> lock(mutex);
                result.track_rows += static_cast<int64_t>(rows.size());
              }
              if (out) out->Append(rows);
              if (stream) stream->Publish(StreamFrameOf(set, tracked));
              if (hooks.on_frame) hooks.on_frame(set, tracked);
            });
  if (Status s = main.Start(); !s.ok()) {
    if (body_out) body_out->Remove();
    if (out) out->Remove();
    return s;
  }
  if (hooks.on_started) hooks.on_started(main);
  Stopwatch wall;
  int64_t next_status = 0;
  int64_t next_flush = 0;
  int64_t next_tick = MonotonicNs() + 1'000'000'000;
  Status write_error;
  // What the status file says is on disk: a reader (or a test killing the main) knows
  // that much survives.
  auto status_json = [&] {
    nlohmann::json j = StatusJson(main.status());
    if (out) {
      j["tracks_on_disk"] = {{"rows", out->flushed_rows()},
                             {"last_frame", out->flushed_last_frame()}};
    }
    if (stream) j["stream"] = ToJson(stream->stats());
    return j;
  };
  while (!stop && !main.Finished() && !(hooks.should_stop && hooks.should_stop())) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (out && MonotonicNs() >= next_flush) {
      // A recording that cannot be written ends the run: going on would only lose more.
      write_error = out->Flush();
      if (body_out && write_error.ok()) write_error = body_out->Flush();
      if (!write_error.ok()) break;
      next_flush = MonotonicNs() + kTrackFlushIntervalNs;
    }
    if (!config.status_out.empty() && MonotonicNs() >= next_status) {
      // A status file that cannot be written is said once a second, and the run goes on:
      // the tracks are what matters.
      if (Status s = WriteJsonFile(config.status_out, status_json()); !s.ok()) {
        spdlog::warn("main: {}", s.message());
      }
      next_status = MonotonicNs() + 1'000'000'000;
    }
    if (hooks.every_second && MonotonicNs() >= next_tick) {
      hooks.every_second(main);
      next_tick += 1'000'000'000;
    }
  }
  result.status = main.status();
  if (hooks.on_stopping) hooks.on_stopping();
  main.Stop();
  if (stream) result.stream = stream->Close();
  result.wall_s = wall.ElapsedSeconds();
  result.peak_rss_bytes = PeakRssBytes();
  if (scenario) result.truth = ScenarioTruth(*scenario, result.status.next_sequence);
  if (out) {
    // The smoothed estimates need the whole run: every row on disk first, then the
    // final tracks.csv (and TRC, C3D) with them.
    if (write_error.ok()) write_error = out->Flush();
    if (body_out) {
      const Status b = body_out->Close();
      if (write_error.ok()) write_error = b;
    }
    if (write_error.ok() && scenario && body_out) {
      const std::vector<BodyRow> truth = ScenarioBodyTruth(*scenario, result.status.next_sequence);
      if (!truth.empty())
        write_error = WriteBodiesCsv(
            (std::filesystem::path(config.out_dir) / "bodies_truth.csv").string(), truth);
    }
    result.tracks = out->rows();
    SmoothTrackRows(config.main_stage.tracker.motion, &result.tracks);
    // A live recording cannot be run again: what reached the disk stays, and the error
    // says up to which frame.
    Status s = write_error.ok()
                   ? FinishRunOutputs(out.get(), config.out_dir, result.truth, true, &result.tracks)
                   : write_error;
    if (!s.ok()) return s;
  }
  if (!config.status_out.empty()) {
    nlohmann::json j = StatusJson(result.status);
    if (out) {
      j["tracks_on_disk"] = {{"rows", out->flushed_rows()},
                             {"last_frame", out->flushed_last_frame()}};
    }
    if (config.stream.enabled()) j["stream"] = ToJson(result.stream);
    j["finished"] = true;
    j["wall_s"] = result.wall_s;
    if (Status s = WriteJsonFile(config.status_out, j); !s.ok()) return s;
  }
  return result;
}

}  // namespace

Result<MainRunResult> RunMain(const MainConfig& config, const std::atomic<bool>& stop,
                              const MainHooks& hooks) {
  Result<MainRunResult> r = RunMainAndWrite(config, stop, hooks);
  if (hooks.on_finished) hooks.on_finished(r.ok() ? Status::Ok() : r.status());
  return r;
}

Status RunNode(const NodeConfig& config, const std::atomic<bool>& stop) {
  NodeOptions options = config.node;
  Result<std::unique_ptr<NodeCameras>> cameras = MakeNodeCameras(config, &options.calibration_hash);
  if (!cameras.ok()) return cameras.status();
  Node node(options, std::move(*cameras));
  if (Status s = node.Start(); !s.ok()) return s;
  while (!stop && !node.main_ended()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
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

  // The tracker settings go into the run folder, so that its configs are complete; main
  // and nodes read them from there.
  std::string tracker_line;
  if (!o.tracker_config.empty()) {
    TrackerOptions tracker;
    if (Status s = ReadTrackerConfigFile(o.tracker_config, &tracker); !s.ok()) return s;
    if (Status s = WriteTextFileAtomically(dir + "/tracker.yaml", TrackerConfigYaml(tracker));
        !s.ok()) {
      return s;
    }
    tracker_line = "tracker: tracker.yaml\n";
  }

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
  const std::string endpoint =
      "tcp://127.0.0.1:" +
      (o.cluster_port == 0 ? std::string("*") : std::to_string(o.cluster_port));
  const double fps = setup->scenario->fps;
  int64_t frames = setup->scenario->NumFrames();
  if (o.duration_s > 0)
    frames = std::min<int64_t>(frames, static_cast<int64_t>(o.duration_s * fps));

  if (!o.insecure) {
    for (int n = 1; n <= o.nodes; ++n) {
      const std::string name = "node" + std::to_string(n);
      Result<CurveKeyPair> k = key_pair(name);
      if (!k.ok()) return k.status();
      fs::copy_file(dir + "/keys/" + name + ".pub", dir + "/keys/allowed/" + name + ".pub",
                    fs::copy_options::overwrite_existing, ec);
      if (ec) return Status::IoError(dir + "/keys/allowed: " + ec.message());
    }
  }
  // A scenario with named rigid bodies: the main tracks them (bodies.csv, the stream,
  // the control app) from their designs, as `ocelli body define --from-scenario` writes.
  bool with_bodies = false;
  for (const SphereBody& b : setup->scenario->bodies) with_bodies |= !b.name.empty();
  if (with_bodies) {
    BodyDefineOptions bo;
    bo.from_scenario = o.scenario;
    bo.out = dir + "/bodies.yaml";
    bo.replace = true;
    if (Result<std::vector<BodyDefinition>> b = DefineBodies(bo); !b.ok()) return b.status();
  }
  {
    std::ofstream cfg(dir + "/main.yaml", std::ios::trunc);
    if (with_bodies) cfg << "bodies: bodies.yaml\n";
    cfg << "# written by ocelli demo\nbind: " << endpoint << "\nscenario: " << o.scenario
        << "\nframes: " << frames << "\nout: .\nstatus_out: status.json\ndeadline_ms: 100\n"
        << "trigger:\n  mode: sequence\n  rate_hz: " << (o.rate_hz > 0 ? o.rate_hz : fps)
        << "\n  max_in_flight: 4\n"
        << tracker_line;
    cfg << "wait_for_cameras: [";
    for (size_t i = 0; i < rig.cameras.size(); ++i)
      cfg << (i ? ", " : "") << rig.cameras[i].camera_id.value;
    cfg << "]\n";
    if (!o.stream_protobuf.empty() || !o.stream_json.empty() || !o.stream_osc.empty()) {
      // On loopback, so that any local program can read it without keys.
      cfg << "stream:\n  insecure: true\n";
      if (!o.stream_protobuf.empty()) cfg << "  protobuf: " << o.stream_protobuf << "\n";
      if (!o.stream_json.empty()) cfg << "  json: " << o.stream_json << "\n";
      if (!o.stream_osc.empty()) cfg << "  osc: \"" << o.stream_osc << "\"\n";
    }
    if (o.insecure) {
      cfg << "insecure: true\n";
    } else {
      cfg << "key: keys/main.key\nallowed_keys: keys/allowed\nnode_keys: {";
      for (int n = 1; n <= o.nodes; ++n) cfg << (n > 1 ? ", " : "") << n << ": node" << n;
      cfg << "}\n";
    }
  }
  Result<MainConfig> main_config = ReadMainConfig(dir + "/main.yaml");
  if (!main_config.ok()) return main_config.status();
  main_config->force = o.force;
  // The nodes are written and started once the main listens: with cluster port 0 only
  // then is the port known.
  std::vector<ChildProcess> children;
  Status nodes_status;
  auto start_nodes = [&](const std::string& endpoint) -> Status {
    for (int n = 1; n <= o.nodes; ++n) {
      std::string cams;
      for (size_t i = n - 1; i < rig.cameras.size(); i += o.nodes) {
        cams += (cams.empty() ? "" : ", ") + std::to_string(rig.cameras[i].camera_id.value);
      }
      const std::string name = "node" + std::to_string(n);
      std::ofstream cfg(dir + "/" + name + ".yaml", std::ios::trunc);
      cfg << "# written by ocelli demo\nnode_id: " << n << "\nmain: " << endpoint
          << "\nsource: sim:" << o.scenario << "\ncameras: [" << cams
          << "]\nthumbnail_interval_ms: 250\n"
          << tracker_line;
      if (o.insecure) {
        cfg << "insecure: true\n";
      } else {
        cfg << "key: keys/" << name << ".key\nmain_public_key: keys/main.pub\n";
      }
      cfg.close();
      if (!cfg) return Status::IoError(dir + "/" + name + ".yaml: cannot write");
      Result<ChildProcess> child = ChildProcess::Spawn(
          {o.exe, "node", "--config", dir + "/" + name + ".yaml"}, dir + "/" + name + ".log");
      if (!child.ok()) return child.status();
      children.push_back(std::move(*child));
    }
    return Status::Ok();
  };
  if (o.progress) {
    *o.progress << "ocelli demo: a main and " << o.nodes << " camera nodes on localhost, "
                << rig.cameras.size() << " simulated cameras (" << o.scenario << "), " << frames
                << " frame sets at " << (o.rate_hz > 0 ? o.rate_hz : fps) << " per second\n"
                << "  output: " << dir << " (tracks.csv, truth.csv, status.json, logs)\n";
    if (!o.control_url.empty()) {
      *o.progress << "  control app: " << o.control_url << " (open it in a browser)\n";
    }
    *o.progress << "  stop:   Ctrl-C (the summary follows)\n";
    o.progress->flush();
  }
  Stopwatch since_start;
  auto print_status = [&](const Main& main) {
    if (!o.progress) return;
    *o.progress << StatusLine(main.status(), main.latest(), since_start.ElapsedSeconds(), o.nodes)
                << std::endl;
  };
  MainHooks run_hooks = hooks;
  run_hooks.on_started = [&](Main& main) {
    const std::vector<std::string> bound = main.status().endpoints;
    nodes_status = bound.empty() ? Status::Internal("demo: the main reports no endpoint")
                                 : start_nodes(bound.front());
    if (!nodes_status.ok()) spdlog::error("demo: {}", nodes_status.message());
    if (hooks.on_started) hooks.on_started(main);
  };
  run_hooks.should_stop = [&] {
    return !nodes_status.ok() || (hooks.should_stop && hooks.should_stop());
  };
  run_hooks.every_second = [&](const Main& main) {
    print_status(main);
    if (hooks.every_second) hooks.every_second(main);
  };
  Result<MainRunResult> run = RunMain(*main_config, stop, run_hooks);
  // Peak RSS from the kernel's account of each node's whole run, once it has exited.
  for (ChildProcess& c : children) c.Signal(SIGTERM);
  std::vector<int64_t> node_rss;
  for (ChildProcess& c : children) {
    if (c.Wait(5) < 0) {
      c.Signal(SIGKILL);
      c.Wait(5);
    }
    node_rss.push_back(c.PeakRssBytes());
  }
  if (!run.ok()) return run.status();
  if (!nodes_status.ok()) return nodes_status;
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
  j["track_rows"] = run->track_rows;
  if (!run->stream.endpoints.empty()) j["stream"] = ToJson(run->stream);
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
