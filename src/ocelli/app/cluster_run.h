// Running the roles from their config files (what `ocelli main`, `ocelli node` and
// `ocelli demo` do; the commands only parse flags and call these).
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "ocelli/app/cluster_config.h"
#include "ocelli/io/csv_tables.h"

namespace ocelli {

struct MainRunResult {
  // The run's rows, when out_dir was set (the files hold them too). Without out_dir they
  // are counted, not kept: a main that runs for days without recording must not grow
  // with every frame set (the soak saw 15 MiB in 10 minutes at 120 frame sets/s).
  std::vector<TrackRow> tracks;
  int64_t track_rows = 0;
  std::vector<TruthRow> truth;  // scenarios only, for the frames processed
  MainStatus status;
  double wall_s = 0;
  int64_t peak_rss_bytes = 0;
  LiveStreamStats stream;  // zero when no stream was configured
};

// Hooks into a running main, e.g. for the control app's server; all optional.
struct MainHooks {
  std::function<void(Main&)> on_started;  // once the main listens
  TrackedSetSink on_frame;                // every processed frame set (processing thread)
  std::function<void()> on_stopping;      // before the main stops: drop references to it
  // Once the run's files are written (or their writing failed: the status says why), as
  // the last thing RunMain does; a reader of the out folder waits for this.
  std::function<void(const Status&)> on_finished;
  std::function<void(const Main&)> every_second;  // while it runs (on the calling thread)
  std::function<bool()> should_stop;              // polled with `stop`: true ends the run
};

// Runs the main until its frames are done (config frames, or the scenario's) or `stop`
// turns true; writes out_dir/tracks.csv (+ truth.csv) and status_out when configured.
// `hooks` (all optional) let a caller see the running main: the control app's server,
// the demo's status line (every_second).
Result<MainRunResult> RunMain(const MainConfig& config, const std::atomic<bool>& stop,
                              const MainHooks& hooks = {});
// Runs a node until `stop`.
Status RunNode(const NodeConfig& config, const std::atomic<bool>& stop);

// `ocelli demo`: a main and `nodes` nodes (child processes of `exe`), cameras of the
// scenario's rig dealt out in turn, CURVE keys made for the run, on loopback.
struct DemoOptions {
  std::string exe;  // the ocelli binary (SelfExecutable())
  std::string scenario = "builtin:paper-circle-xy-3";
  double duration_s = 0;    // 0: the scenario's length
  int cluster_port = 7100;  // 0: any free port (the nodes are told the one bound)
  std::string out_dir;      // empty: a temporary folder
  bool force = false;       // overwrite an earlier run's tracks in out_dir
  int nodes = 2;
  bool insecure = false;
  double rate_hz = 0;  // 0: the scenario's fps (real time)
  // Tracker settings (docs/tracker-config.md) for main and nodes; empty: the defaults.
  std::string tracker_config;
  // Where the progress goes: a header (what runs, where the output goes, how to stop),
  // then one status line a second. Null: silent.
  std::ostream* progress = nullptr;
  std::string control_url;  // the control app's address, for the header (empty: none)
  // The live stream (docs/stream.md), plaintext on loopback: endpoints such as
  // tcp://127.0.0.1:7201 (port 0: any free one; status.json names it) and an OSC
  // HOST:PORT. Empty: off.
  std::string stream_protobuf;
  std::string stream_json;
  std::string stream_osc;
};

// One line of a running main's state: frame sets/s, markers tracked, nodes online,
// latency (what `ocelli demo` prints every second). `expected_nodes`: how many nodes the
// run waits for (0: not known).
std::string StatusLine(const MainStatus& status, const LatestMarkers& latest, double elapsed_s,
                       int expected_nodes = 0);
// Returns the summary JSON (frame sets, rates, latency, accuracy against truth).
Result<nlohmann::json> RunDemo(const DemoOptions& options, const std::atomic<bool>& stop,
                               const MainHooks& hooks = {});

}  // namespace ocelli
