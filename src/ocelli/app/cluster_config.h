// Config files of `ocelli node --config FILE` and `ocelli main --config FILE` (YAML;
// docs/cluster-setup.md has both, annotated). Relative paths are relative to the file.
// Every error names the file and the key ("main.yaml: trigger.rate_hz: expected a
// number, got 'fast'"); unknown keys are errors too, so a typo never passes silently.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ocelli/capture/aravis_source.h"
#include "ocelli/cluster/main_node.h"
#include "ocelli/cluster/node.h"
#include "ocelli/pipeline/camera_stage.h"
#include "ocelli/pipeline/main_stage.h"
#include "ocelli/stream/live_stream.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct NodeConfig {
  NodeOptions node;  // node_id, main, insecure, key, main_public_key, ...
  // sim:builtin:NAME | sim:FILE (the simulator) | dir:DIR (cam<k>/<frame>.png) |
  // video:DIR (cam<k>.avi ...) | aravis (live cameras, see `aravis`).
  std::string source;
  std::vector<CameraId> cameras;  // the source's cameras this node owns
  // dir:, video:, aravis: the rig file with (at least) this node's cameras (dir:,
  // video: default DIR/rig.yaml).
  std::string rig_path;
  // aravis: one device per entry of `cameras`, the primary first, and the capture
  // settings (capture/aravis_source.h).
  AravisSourceOptions aravis;
  uint64_t seed = 1;                // simulator noise seed (same as `ocelli track --seed`)
  double sphere_radius_mm = -1;     // < 0: the scenario's
  CameraStageOptions camera_stage;  // detector, radii
  // Benchmarks: precompute this many frames' observations at start and replay them, so
  // the node sends at full rate (0: off).
  int64_t replay_frames = 0;
  // With replay_frames: replay them over and over, without end (scripts/soak).
  bool replay_loop = false;
};

struct MainConfig {
  MainOptions main;
  std::string scenario;  // sim scenario: its rig, frame count and truth
  std::string rig_path;  // or a rig file (live cameras)
  MainStageOptions main_stage;
  // Rigid bodies to track (docs/bodies.md; read into main_stage.bodies); out_dir then
  // gets bodies.csv (and bodies_truth.csv for scenarios with named bodies).
  std::string bodies_path;
  std::string out_dir;                         // tracks.csv (and truth.csv for scenarios)
  std::vector<std::string> formats = {"csv"};  // of the tracks in out_dir: csv, trc, c3d
  std::string status_out;                      // status JSON, rewritten every second and at the end
  bool force = false;  // overwrite an earlier run's outputs in out_dir (`ocelli main --force`)
  // The live stream to other programs (`stream:`; docs/stream.md); off unless configured.
  LiveStreamOptions stream;
};

Result<NodeConfig> ReadNodeConfig(const std::string& path);
Result<MainConfig> ReadMainConfig(const std::string& path);

// The node's cameras as the config says (a SimSource of its cameras + CameraStages), and
// the rig hash it registers with.
Result<std::unique_ptr<NodeCameras>> MakeNodeCameras(const NodeConfig& config,
                                                     std::string* calibration_hash);

}  // namespace ocelli
