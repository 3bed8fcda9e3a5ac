// Scenarios: everything the simulator needs to make a recording with known truth — a
// rig, rigid bodies carrying spheres and their motion (or marker trajectories replayed
// from a CSV), dark occluders, the frame rate and duration, and how images look. Or, for
// calibration, the chessboard in a list of poses.
//
// A scenario is a YAML file (docs/scenario-format.md) or a built-in (`builtin:NAME`,
// BuiltinScenarioNames()). Frame k is at time start_time_s + k / fps; a frame's images
// are deterministic in (seed, frame, camera) so any frame or camera can be rendered
// alone and nodes rendering different cameras of one scenario agree.
#pragma once

#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/scene/chessboard.h"
#include "ocelli/scene/detection.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/trajectory.h"
#include "ocelli/util/status.h"

namespace ocelli {

// A rigid body: spheres at fixed offsets from its origin, moved by a trajectory and
// optionally spinning about an axis through its origin.
struct SphereBody {
  // A named body is a rigid body to track (docs/bodies.md): the simulator writes its true
  // pose (bodies_truth.csv) and its design can be derived from the scenario. Empty: just
  // spheres (the papers' targets).
  std::string name;
  std::vector<MarkerId> markers;            // one per sphere, unique in the scenario
  std::vector<Eigen::Vector3d> offsets_mm;  // sphere centres in the body frame
  double radius_mm = 10;                    // the papers' spheres: 20 mm diameter
  Trajectory trajectory;                    // of trajectory_point_in_body_mm, in world mm
  // The body point the trajectory moves and every rotation turns about: the origin by
  // default; a stylus's tip for a pivot or a touch (the tip stays put while it turns).
  Eigen::Vector3d trajectory_point_in_body_mm = Eigen::Vector3d::Zero();
  // The rotation at time t: spin(t) * world_from_body0 * wobble(t), where spin turns
  // about spin_axis (world frame) at spin_rad_per_s and wobble rocks about
  // wobble_axis_in_body by wobble_amplitude_rad * sin(wobble_rad_per_s * t) (a stylus
  // tilted to and fro while it turns: rotations about two axes).
  Eigen::Quaterniond world_from_body0 = Eigen::Quaterniond::Identity();  // at t = 0
  Eigen::Vector3d spin_axis = Eigen::Vector3d::UnitZ();                  // world frame
  double spin_rad_per_s = 0;
  Eigen::Vector3d wobble_axis_in_body = Eigen::Vector3d::UnitX();
  double wobble_amplitude_rad = 0;
  double wobble_rad_per_s = 0;
  // Seconds added to the scenario time before evaluating the trajectory (so bodies can
  // share a motion shape but not be in step).
  double time_offset_s = 0;
  // > 0: one sphere at a time is taken away (not rendered, not in the truth): in the n + 1
  // slots of this length that repeat from t = 0, slot i < n hides sphere i, slot n none.
  double hide_one_marker_period_s = 0;
  // The body exists (is rendered, is in the truth) at scenario times t with
  // present_from_s <= t < present_until_s: a ball thrown, then picked up.
  double present_from_s = -std::numeric_limits<double>::infinity();
  double present_until_s = std::numeric_limits<double>::infinity();
  bool PresentAt(double t) const { return t >= present_from_s && t < present_until_s; }
  // The sphere hidden at scenario time t, or -1.
  int HiddenMarkerAt(double t) const;
  // world_from_body at scenario time t (the trajectory's position, the spun rotation).
  Rigid3d WorldFromBodyAt(double t) const;
};

struct SimFrame {
  int64_t index = 0;
  double time_s = 0;
  std::vector<SphereInstance> spheres;  // with velocities (for motion blur)
};

// Ground truth of one sphere in one camera for one frame.
struct SphereTruth2d {
  int64_t frame = 0;
  CameraId camera;
  MarkerId marker;
  std::optional<Eigen::Vector2d> uv_px;  // the projected 3-D centre; nullopt if behind
  SphereVisibility visibility;
};

struct Scenario {
  std::string name;
  Rig rig;
  std::vector<SphereBody> bodies;
  // Replay: markers from a recorded truth.csv, each a sphere of replay_radius_mm.
  std::optional<RecordedMotion> replay;
  double replay_radius_mm = 10;
  std::vector<Occluder> occluders;
  double fps = 30;          // frames per second
  double start_time_s = 0;  // time of frame 0
  double duration_s = 10;   // frames span [start, start + duration]
  RenderOptions render;     // appearance, noise, supersampling, exposure
  // > 0: the scenario simulates detections, not images. A camera's detections are the
  // projected centres of the spheres it sees (whole, in front, at most half hidden) with
  // Gaussian noise of this standard deviation per coordinate, and their image radii;
  // spheres whose discs overlap give one detection flagged merged. For what the renderer
  // does not make well: far, fast, motion-blurred balls whose detections scatter by
  // pixels. `ocelli track` runs them; nodes (which need images) refuse them.
  double detection_noise_px = 0;
  bool SimulatesDetections() const { return detection_noise_px > 0; }
  // Calibration scenarios: when board_poses is non-empty frame k shows the board at
  // board_poses[k] (and no spheres), NumFrames() = board_poses.size().
  ChessboardSpec board;
  std::vector<Rigid3d> board_poses;  // world_from_board

  bool IsBoard() const { return !board_poses.empty(); }
  int NumFrames() const;
  double FrameTime(int k) const { return start_time_s + k / fps; }
  // The spheres at frame k (k may exceed NumFrames(); motion continues or holds).
  SimFrame Frame(int k) const;
  // One 8-bit grey image per camera of `rig`, in rig order.
  std::vector<cv::Mat> RenderFrame(int k, uint64_t seed) const;
  // The image of rig.cameras[camera_index] alone (what a node with that camera renders).
  cv::Mat RenderCamera(int k, int camera_index, uint64_t seed) const;
  // Detection-level scenarios: the detections of rig.cameras[camera_index] at frame k,
  // deterministic in (seed, frame, camera) like the images.
  std::vector<Detection> SimulateDetections(int k, int camera_index, uint64_t seed) const;
  // Projected centres and visibility of every sphere in every camera at frame k.
  std::vector<SphereTruth2d> Truth2d(int k) const;
  // Board scenarios: the 49 corners of the board at frame k in world mm (index order of
  // chessboard.h).
  std::vector<Eigen::Vector3d> BoardCornersInWorld(int k) const;
  // "" if consistent, else what is wrong.
  std::string Validate() const;
};

// The noise seed of one camera's image of one frame: a hash of the three, so every
// frame and camera can be rendered on its own and agree with a full run.
uint64_t FrameCameraSeed(uint64_t seed, int64_t frame, CameraId camera);

// `builtin:NAME` or a YAML file path. Errors name the file, the line and the key
// ("walk.yaml:12: bodies[0].trajectory: missing key 'radius_mm'"); never throws.
Result<Scenario> LoadScenario(const std::string& spec);
// Parses scenario YAML text; `name` is used in messages, `base_dir` resolves relative
// paths (rig files, replay CSVs).
Result<Scenario> ParseScenarioYaml(const std::string& text, const std::string& name,
                                   const std::string& base_dir);
std::vector<std::string> BuiltinScenarioNames();
// The built-in by name (without "builtin:"); NotFound listing the names if unknown.
Result<Scenario> BuiltinScenario(const std::string& name);
// The papers' rig of four 640x480 cameras (8 mm lens, 6.7 um pixels: f = 1194 px), 1.2 m
// from the working volume's centre (the world origin, z up), at azimuths 45, 135, 225,
// 315 degrees and 45 degrees elevation, with mild OpenCV distortion (k1, k2, p1, p2).
Rig PaperRig();
// The room's rig (room-wand-8, room-lframe-8, room-markers-8): 8 cameras of 1280x1024,
// f = 1100 px, mild OpenCV distortion, 2.5 m up at the corners and wall middles of a
// 5 x 4 m room centred on the origin (floor z = 0), looking at (0, 0, 900) mm.
Rig RoomRig();
// ball-far-3's rig: 3 cameras of 1280x720 around a 16 x 6 m field centred on the origin
// (ground z = 0), 13-18 m from its centre, 2.5-5 m up, f = 700-1250 px.
Rig BallFieldRig();
// studio-8's rig: 8 cameras of 1280x1024, f = 1100 px, mild distortion, on a ring of
// 3.5 m radius about the origin (floor z = 0) at azimuths 22.5 + 45 k degrees,
// alternately 1.9 and 2.6 m up, looking at (0, 0, 950) mm.
Rig StudioRig();

// Writes DIR/rig.yaml, DIR/cam<id>/<frame:06d>.png, DIR/truth.csv
// (frame,time_s,marker,x_mm,y_mm,z_mm), DIR/truth_2d.csv
// (frame,camera,marker,u_px,v_px,visible) and for board scenarios DIR/board_truth.csv
// (frame,corner,x_mm,y_mm,z_mm). Detection-level scenarios write DIR/detections.csv
// (the `ocelli detect` format) instead of images. max_frames < 0: all frames.
Status WriteSimulation(const Scenario& scenario, const std::string& out_dir, int max_frames,
                       uint64_t seed);

}  // namespace ocelli
