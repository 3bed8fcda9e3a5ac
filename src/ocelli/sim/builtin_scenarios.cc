// The built-in scenarios (names in docs/simulator.md): the papers' rig and motions, the board
// for the accuracy table, three harder ones, three with rigid bodies, and the probe parts.
#include <cmath>
#include <sstream>
#include <tuple>

#include "ocelli/sim/probe_parts.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/sim/stylus_scenarios.h"

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180.0;
// The papers' cameras: PixeLINK PL-A741 (6.7 um pixels) with an 8 mm lens.
constexpr double kPaperFocalPx = 8.0 / 0.0067;
constexpr double kPaperDistanceMm = 1200;
constexpr double kPaperElevationDeg = 45;

const char* const kPaperMotions[] = {"scurve-y", "circle-xy", "circle-yz", "circle-zx",
                                     "helix-x",  "helix-y",   "helix-z"};

// The papers' targets: one sphere of 20 mm diameter, or three in a line 50 mm apart on
// one rigid body (the line along world x, which no camera of the rig looks along).
SphereBody PaperBody(int n) {
  SphereBody body;
  body.radius_mm = 10;
  if (n == 1) {
    body.offsets_mm = {Eigen::Vector3d::Zero()};
  } else {
    body.offsets_mm = {Eigen::Vector3d(-50, 0, 0), Eigen::Vector3d(0, 0, 0),
                       Eigen::Vector3d(50, 0, 0)};
  }
  for (size_t i = 0; i < body.offsets_mm.size(); ++i) body.markers.push_back(MarkerId(i));
  return body;
}

Trajectory PaperMotion(const std::string& motion) {
  Trajectory tr;
  if (motion == "scurve-y") {
    tr.type = Trajectory::Type::kSCurve;
    tr.position_mm = Eigen::Vector3d(0, -150, 0);
    tr.direction = Eigen::Vector3d::UnitY();
    tr.distance_mm = 300;
    tr.cruise_mm_per_s = 40;
    tr.accel_mm_per_s2 = 20;
  } else if (motion.rfind("circle-", 0) == 0) {
    tr.type = Trajectory::Type::kCircle;
    tr.plane = motion.substr(7);
    tr.radius_mm = 100;
    tr.rad_per_s = 0.05;
  } else {
    tr.type = Trajectory::Type::kHelix;
    tr.plane = motion.substr(6);  // the axis
    tr.radius_mm = 100;
    tr.rad_per_s = 0.05;
    tr.axial_mm_per_s = 2.5;
    tr.length_mm = 200;
  }
  return tr;
}

Scenario PaperBase(const std::string& name) {
  Scenario s;
  s.name = "builtin:" + name;
  s.rig = PaperRig();
  s.fps = 30;
  s.render.appearance = Appearance::kRetroReflective;
  s.render.noise_sigma = 1.0;
  return s;
}

Scenario PaperMotionScenario(const std::string& motion, int n) {
  Scenario s = PaperBase("paper-" + motion + "-" + std::to_string(n));
  SphereBody body = PaperBody(n);
  body.trajectory = PaperMotion(motion);
  s.duration_s = body.trajectory.Duration();
  s.bodies.push_back(body);
  return s;
}

Eigen::Quaterniond RotationXYZDeg(double rx, double ry, double rz) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rz * kDeg, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(ry * kDeg, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(rx * kDeg, Eigen::Vector3d::UnitX()));
}

// The board lying face up near the origin, tilted and turned: every camera of the rig
// sees it at 30-60 degrees from its normal, where corner detection still works.
Scenario PaperBoard() {
  Scenario s = PaperBase("paper-board");
  s.render.noise_sigma = 1.0;
  s.render.background = 40;
  struct Pose {
    double rx, ry, rz, x, y, z;
  };
  const Pose poses[] = {
      {0, 0, 0, 0, 0, 0},       {12, 0, 15, 30, -20, 10},   {-12, 0, -20, -30, 20, -10},
      {0, 12, 40, 20, 30, 20},  {0, -12, -35, -20, -30, 0}, {8, 8, 70, 0, 40, -20},
      {-8, 10, 110, 40, 0, 15}, {10, -8, 160, -40, 10, 5},
  };
  for (const Pose& p : poses) {
    // Rotate about the board's centre, which sits at (x, y, z) in the world.
    const ChessboardSpec& b = s.board;
    const Eigen::Vector3d centre_in_board(0.5 * (b.squares_x - 2) * b.square_mm,
                                          0.5 * (b.squares_y - 2) * b.square_mm, 0);
    const Eigen::Quaterniond R = RotationXYZDeg(p.rx, p.ry, p.rz);
    s.board_poses.push_back(Rigid3d(R, Eigen::Vector3d(p.x, p.y, p.z) - (R * centre_in_board)));
  }
  s.duration_s = (s.board_poses.size() - 1) / s.fps;
  return s;
}

// Twelve single spheres swinging (amplitude 150 mm, 0.8 rad/s) along horizontal lines:
// six pairs, each pair at its own height (30 mm apart) with its two lines crossing at
// 60 degrees on the vertical axis, a quarter period out of step. Paths cross in 3-D
// (within a pair) and images cross in every camera (across pairs), yet no two spheres
// ever come closer than 30 mm, centre to centre.
Scenario Crossing12() {
  Scenario s = PaperBase("crossing-12");
  s.duration_s = 20;
  for (int k = 0; k < 12; ++k) {
    const int pair = k / 2, member = k % 2;
    SphereBody body;
    body.radius_mm = 10;
    body.offsets_mm = {Eigen::Vector3d::Zero()};
    body.markers = {MarkerId(k)};
    const double az = (pair * 30 + member * 60) * kDeg;
    const Eigen::Vector3d d(std::cos(az), std::sin(az), 0);
    body.trajectory.type = Trajectory::Type::kLissajous;
    body.trajectory.center_mm = Eigen::Vector3d(0, 0, (pair - 2.5) * 30);
    // A line is a Lissajous figure with one frequency and one phase on all axes.
    body.trajectory.amplitude_mm = 150 * d;
    body.trajectory.rad_per_s3 = Eigen::Vector3d::Constant(0.8);
    body.trajectory.phase3_rad = Eigen::Vector3d::Constant(pair * M_PI / 6 + member * M_PI / 2);
    s.bodies.push_back(body);
  }
  return s;
}

// The papers' three-sphere body on a 100 mm circle (0.5 rad/s), with a dark box between
// camera 0 and one stretch of the path and a dark ball between camera 2 and another:
// markers vanish from one camera for a while and come back.
Scenario Occlusion3() {
  Scenario s = PaperBase("occlusion-3");
  SphereBody body = PaperBody(3);
  body.trajectory.type = Trajectory::Type::kCircle;
  body.trajectory.plane = "xy";
  body.trajectory.radius_mm = 100;
  body.trajectory.rad_per_s = 0.5;
  s.duration_s = body.trajectory.Duration();
  s.bodies.push_back(body);
  const Eigen::Vector3d eye0 = s.rig.cameras[0].CenterInWorld();
  const Eigen::Vector3d eye2 = s.rig.cameras[2].CenterInWorld();
  Occluder box;
  box.shape = Occluder::Shape::kBox;
  const Eigen::Vector3d p0(100, 0, 0);  // the path's point at angle 0
  box.center_in_world = eye0 + 0.6 * (p0 - eye0);
  box.half_extents_mm = Eigen::Vector3d(35, 35, 35);
  box.world_from_box = RotationXYZDeg(0, 0, 45);
  s.occluders.push_back(box);
  Occluder ball;
  ball.shape = Occluder::Shape::kSphere;
  const Eigen::Vector3d p2(0, 100, 0);  // the path's point at angle pi/2
  ball.center_in_world = eye2 + 0.6 * (p2 - eye2);
  ball.radius_mm = 40;
  s.occluders.push_back(ball);
  return s;
}

// Fast motion: the three-sphere body whirled on a 120 mm circle at 8 rad/s (the body
// turning with it, so the spheres run at 0.6-1.4 m/s), 400 fps, 2 ms exposure: streaks
// of about 3 px.
Scenario Fast3() {
  Scenario s = PaperBase("fast-3");
  SphereBody body = PaperBody(3);
  body.trajectory.type = Trajectory::Type::kCircle;
  body.trajectory.plane = "xy";
  body.trajectory.radius_mm = 120;
  body.trajectory.rad_per_s = 8;
  body.spin_axis = Eigen::Vector3d::UnitZ();
  body.spin_rad_per_s = 8;
  s.bodies.push_back(body);
  s.fps = 400;
  s.duration_s = 2;
  s.render.exposure_s = 0.002;
  s.render.noise_sigma = 2.0;
  return s;
}

// Rigid bodies to track as bodies (docs/bodies.md): 16 mm spheres (radius 8 mm), each
// design with all its distances at least 6 mm apart, so no design is symmetric and none
// fits another (bodies/body_definition.h).
constexpr double kBodySphereRadiusMm = 8;

SphereBody NamedBody(const std::string& name, std::vector<Eigen::Vector3d> offsets,
                     int64_t first_marker) {
  SphereBody body;
  body.name = name;
  body.radius_mm = kBodySphereRadiusMm;
  body.offsets_mm = std::move(offsets);
  for (size_t i = 0; i < body.offsets_mm.size(); ++i)
    body.markers.push_back(MarkerId(first_marker + static_cast<int64_t>(i)));
  return body;
}

// The wand: four markers on a 160 mm stick with two side arms, origin near the centroid.
std::vector<Eigen::Vector3d> WandDesign() {
  return {{-80, -10, -10}, {80, -10, -10}, {-30, 60, -10}, {20, -40, 30}};
}

// A 4-marker wand waved fast: a Lissajous figure of 150 x 100 x 60 mm at 3-4 rad/s (up to
// about 0.7 m/s) while it turns at 2.5 rad/s about a tilted axis; 100 fps, 1 ms exposure.
Scenario BodyWandFast() {
  Scenario s = PaperBase("body-wand-fast");
  SphereBody wand = NamedBody("wand", WandDesign(), 0);
  wand.trajectory.type = Trajectory::Type::kLissajous;
  wand.trajectory.amplitude_mm = Eigen::Vector3d(150, 100, 60);
  wand.trajectory.rad_per_s3 = Eigen::Vector3d(3.0, 4.0, 3.5);
  wand.trajectory.phase3_rad = Eigen::Vector3d(0, M_PI / 3, M_PI / 5);
  wand.world_from_body0 = RotationXYZDeg(20, -10, 30);
  wand.spin_axis = Eigen::Vector3d(0.3, 0.5, 1).normalized();
  wand.spin_rad_per_s = 2.5;
  s.bodies.push_back(wand);
  s.fps = 100;
  s.duration_s = 3;
  s.render.exposure_s = 0.001;
  return s;
}

// Two drones of different designs (5 and 4 markers) flying straight lines that cross
// above the origin, 80 mm apart in height, each yawing slowly: in every camera their
// images pass through each other.
Scenario DroneCrossing2() {
  Scenario s = PaperBase("drone-crossing-2");
  SphereBody a =
      NamedBody("drone-a", {{100, 0, 0}, {0, 80, 5}, {-90, 0, 15}, {0, -60, 0}, {30, 30, 40}}, 0);
  SphereBody b =
      NamedBody("drone-b", {{70, 20, 0}, {-20, 90, 0}, {-80, -30, 10}, {10, -70, 25}}, 10);
  const Eigen::Vector3d dir_a(1, 0, 0), dir_b(std::cos(70 * kDeg), std::sin(70 * kDeg), 0);
  for (auto [body, dir, z, yaw] :
       {std::tuple{&a, dir_a, 40.0, 0.4}, std::tuple{&b, dir_b, -40.0, -0.3}}) {
    body->trajectory.type = Trajectory::Type::kLissajous;
    body->trajectory.center_mm = Eigen::Vector3d(0, 0, z);
    body->trajectory.amplitude_mm = 220 * dir;
    body->trajectory.rad_per_s3 = Eigen::Vector3d::Constant(0.7);
    body->trajectory.phase3_rad = Eigen::Vector3d::Constant(-M_PI / 2);
    body->spin_axis = Eigen::Vector3d::UnitZ();
    body->spin_rad_per_s = yaw;
  }
  s.bodies = {a, b};
  s.duration_s = M_PI / 0.7;  // one pass each way through the centre
  return s;
}

// A 4-marker body on the papers' 100 mm circle (0.5 rad/s, turning at 0.3 rad/s), one of
// its markers taken away at a time: 0.5 s each in turn, then 0.5 s with all four.
Scenario BodyOccluded1() {
  Scenario s = PaperBase("body-occluded-1");
  SphereBody body =
      NamedBody("probe", {{-60, -35, 0}, {75, -20, 5}, {10, 55, -10}, {-15, 0, 60}}, 0);
  body.trajectory.type = Trajectory::Type::kCircle;
  body.trajectory.plane = "xy";
  body.trajectory.radius_mm = 100;
  body.trajectory.rad_per_s = 0.5;
  body.spin_axis = Eigen::Vector3d(0.2, -0.3, 1).normalized();
  body.spin_rad_per_s = 0.3;
  body.hide_one_marker_period_s = 0.5;
  s.bodies.push_back(body);
  s.duration_s = 5;
  return s;
}

// The room: 8 cameras of 1280x1024 (f = 1100 px, mild distortion) around a 5 x 4 m room,
// 2.5 m up at its corners and the middles of its walls, looking at (0, 0, 0.9 m); the
// world origin on the floor at the room's centre, z up.
Scenario RoomBase(const std::string& name) {
  Scenario s;
  s.name = "builtin:" + name;
  s.rig = RoomRig();
  s.fps = 30;
  s.render.appearance = Appearance::kRetroReflective;
  s.render.noise_sigma = 1.0;
  return s;
}

// A 500 mm wand of 20 mm markers at `along_mm` (from its first end, 0 ... 500) waved
// through the room for 60 s: its centre on a Lissajous figure over most of the room, the
// wand turning about a tilted axis so it is seen at every orientation.
Scenario RoomWand(const std::string& name, const std::vector<double>& along_mm) {
  Scenario s = RoomBase(name);
  SphereBody wand;
  wand.radius_mm = 10;
  for (size_t k = 0; k < along_mm.size(); ++k) {
    wand.offsets_mm.push_back(Eigen::Vector3d(along_mm[k] - 250, 0, 0));
    wand.markers.push_back(MarkerId(static_cast<int64_t>(k)));
  }
  wand.trajectory.type = Trajectory::Type::kLissajous;
  wand.trajectory.center_mm = Eigen::Vector3d(0, 0, 1100);
  wand.trajectory.amplitude_mm = Eigen::Vector3d(1600, 1200, 600);
  wand.trajectory.rad_per_s3 = Eigen::Vector3d(0.31, 0.47, 0.83);
  wand.trajectory.phase3_rad = Eigen::Vector3d(0, 0.5, 1.0);
  wand.world_from_body0 = RotationXYZDeg(0, 50, 20);
  wand.spin_axis = Eigen::Vector3d(0.3, 0.6, 0.74).normalized();
  wand.spin_rad_per_s = 1.3;
  s.bodies.push_back(wand);
  s.duration_s = 60;
  return s;
}

// The 3-marker wand: 0, 165 and 500 mm.
Scenario RoomWand8() { return RoomWand("room-wand-8", {0, 165, 500}); }

// The 2-marker wand (two ends 500 mm apart, alike), on the same path.
Scenario RoomWand2Markers8() { return RoomWand("room-wand2-8", {0, 500}); }

// The L-frame lying on the floor at the origin (LFrameSpec's default: markers at the
// corner, 200 and 500 mm along +x, 300 mm along +y, centres 10 mm above the floor), for
// `ocelli calibrate world --lframe`; 1 s.
Scenario RoomLFrame8() {
  Scenario s = RoomBase("room-lframe-8");
  SphereBody frame;
  frame.radius_mm = 10;
  frame.offsets_mm = {Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(200, 0, 10),
                      Eigen::Vector3d(500, 0, 10), Eigen::Vector3d(0, 300, 10)};
  frame.markers = {MarkerId(0), MarkerId(1), MarkerId(2), MarkerId(3)};
  s.bodies.push_back(frame);
  s.duration_s = 1;
  return s;
}

// A studio-like scene in the room: six single markers (20 mm) moving on their own
// Lissajous figures at 0.3-1 m/s through the middle of the room; 10 s.
Scenario RoomMarkers8() {
  Scenario s = RoomBase("room-markers-8");
  for (int k = 0; k < 6; ++k) {
    SphereBody m;
    m.radius_mm = 10;
    m.offsets_mm = {Eigen::Vector3d::Zero()};
    m.markers = {MarkerId(k)};
    m.trajectory.type = Trajectory::Type::kLissajous;
    m.trajectory.center_mm = Eigen::Vector3d(-600 + 240 * k, 300 - 120 * k, 900 + 60 * k);
    m.trajectory.amplitude_mm = Eigen::Vector3d(700, 500, 300);
    m.trajectory.rad_per_s3 = Eigen::Vector3d(0.5 + 0.07 * k, 0.7 - 0.05 * k, 0.9);
    m.trajectory.phase3_rad = Eigen::Vector3d(0.9 * k, 0.4 * k, 1.3 * k);
    s.bodies.push_back(m);
  }
  s.duration_s = 10;
  return s;
}
// A ball game seen from far: a 40 mm ball (radius 20 mm) thrown six times across a
// 16 x 6 m field at up to 10 m/s, bouncing on the ground (z = 0) until it lies still,
// then picked up 0.4 s later and thrown again from elsewhere 0.8 s after that. Three
// cameras of 1280x720 (BallFieldRig) see it from 5 to 25 m at 25 fps, with detections
// scattered by 2 px (motion blur and a ball 1-6 px in radius): a detection-level
// scenario. Each throw is a marker of its own (ids 0-5).
Scenario BallFar3() {
  Scenario s;
  s.name = "builtin:ball-far-3";
  s.rig = BallFieldRig();
  s.fps = 25;
  s.detection_noise_px = 2.0;
  struct Throw {
    Eigen::Vector3d start_mm, velocity_mm_per_s;
  };
  const Throw throws[] = {
      {{-6000, -1500, 1500}, {4500, 1200, 7500}}, {{6000, 2000, 1800}, {-5000, -1500, 6000}},
      {{-2000, 2800, 1200}, {2000, -1800, 8500}}, {{4000, -2500, 2000}, {-3500, 2500, 4000}},
      {{-7000, 0, 1000}, {5000, 300, 8000}},      {{1000, 500, 2500}, {-2500, 1500, -3000}},
  };
  double t = 0.2;
  int64_t id = 0;
  for (const Throw& th : throws) {
    SphereBody ball;
    ball.radius_mm = 20;
    ball.offsets_mm = {Eigen::Vector3d::Zero()};
    ball.markers = {MarkerId(id++)};
    Trajectory& tr = ball.trajectory;
    tr.type = Trajectory::Type::kBallistic;
    tr.position_mm = th.start_mm;
    tr.velocity_mm_per_s = th.velocity_mm_per_s;
    tr.floor_z_mm = ball.radius_mm;
    tr.restitution = 0.55;
    tr.bounce_friction = 0.6;
    ball.time_offset_s = -t;
    ball.present_from_s = t;
    ball.present_until_s = t + tr.Duration() + 0.4;
    t = ball.present_until_s + 0.8;
    s.bodies.push_back(ball);
  }
  s.duration_s = t;
  return s;
}

// A motion-capture studio: 8 cameras of 1280x1024 on a 3.5 m ring (StudioRig), four
// walking figures of 10 markers of 14 mm each (head, shoulders, elbows, wrists, hips,
// knees; ids 10 f + k), 1.6-3 px in radius in the images. The figures walk on circles
// of 0.6-1.3 m about the studio's centre at 0.35-0.6 m/s, facing where they go, two of
// them the other way round, so they pass each other and their markers' images cross and
// touch. Each figure loses one marker at a time for 0.8 s in turn (a marker taped on
// badly, an arm in front): gaps the tracker must bridge keeping the ids. 30 fps, 10 s.
Scenario Studio8() {
  Scenario s;
  s.name = "builtin:studio-8";
  s.rig = StudioRig();
  s.fps = 30;
  s.duration_s = 10;
  s.render.appearance = Appearance::kRetroReflective;
  s.render.noise_sigma = 1.0;
  // Body frame: x forward, y to the left, z up; the feet at z = 0.
  const std::vector<Eigen::Vector3d> figure = {
      {20, 0, 1720},  {0, 190, 1450},  {0, -190, 1450}, {-30, 260, 1150}, {-30, -260, 1150},
      {60, 240, 900}, {90, -250, 880}, {0, 120, 950},   {0, -120, 950},   {60, 90, 500}};
  struct Walk {
    double radius_mm, rad_per_s, phase_rad;
  };
  const Walk walks[] = {{1300, 0.45, 0.0}, {1300, 0.45, M_PI}, {700, -0.6, 0.8}, {1000, -0.4, 2.6}};
  for (int f = 0; f < 4; ++f) {
    SphereBody body;
    body.radius_mm = 7;
    body.offsets_mm = figure;
    for (int k = 0; k < static_cast<int>(figure.size()); ++k)
      body.markers.push_back(MarkerId(10 * f + k));
    const Walk& w = walks[f];
    body.trajectory.type = Trajectory::Type::kCircle;
    body.trajectory.plane = "xy";
    body.trajectory.radius_mm = w.radius_mm;
    body.trajectory.rad_per_s = w.rad_per_s;
    body.trajectory.phase_rad = w.phase_rad;
    // Facing along the path: the tangent's heading at t = 0, turning with the walk.
    const double heading = w.phase_rad + (w.rad_per_s > 0 ? M_PI / 2 : -M_PI / 2);
    body.world_from_body0 =
        Eigen::Quaterniond(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()));
    body.spin_axis = Eigen::Vector3d::UnitZ();
    body.spin_rad_per_s = w.rad_per_s;
    body.hide_one_marker_period_s = 0.8;
    body.time_offset_s = 0.27 * f;  // the gaps not in step
    s.bodies.push_back(body);
  }
  return s;
}

}  // namespace

Rig StudioRig() {
  Rig rig;
  for (int k = 0; k < 8; ++k) {
    Camera cam;
    cam.camera_id = CameraId(k);
    cam.model_id = CameraModelId::kOpenCV;
    cam.width = 1280;
    cam.height = 1024;
    cam.params = {
        1100,  1100.5, 639.5 + (k % 3) - 1, 511.5 - (k % 2), -0.05 - 0.004 * k, 0.02, 1e-4,
        -1e-4, 0.0};
    const double az = (22.5 + 45 * k) * kDeg;
    const double up = k % 2 ? 2600 : 1900;  // two heights, so no two share an epipolar plane
    const Eigen::Vector3d eye(3500 * std::cos(az), 3500 * std::sin(az), up);
    cam.cam_from_world = LookAt(eye, Eigen::Vector3d(0, 0, 950), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(cam);
  }
  return rig;
}

Rig BallFieldRig() {
  Rig rig;
  // Eyes and where each looks, mm; f in px.
  const double eyes[3][3] = {{0, -13000, 3500}, {-18000, 2500, 5000}, {9500, 7000, 2500}};
  const double looks[3][3] = {{0, 0, 1000}, {-1000, 0, 800}, {0, 0, 900}};
  const double focal[3] = {760, 950, 700};
  for (int k = 0; k < 3; ++k) {
    Camera cam;
    cam.camera_id = CameraId(k);
    cam.model_id = CameraModelId::kOpenCV;
    cam.width = 1280;
    cam.height = 720;
    cam.params = {focal[k], focal[k], 639.5 + k, 359.5 - k, -0.05, 0.02, 0, 0, 0};
    cam.cam_from_world =
        LookAt(Eigen::Vector3d(eyes[k][0], eyes[k][1], eyes[k][2]),
               Eigen::Vector3d(looks[k][0], looks[k][1], looks[k][2]), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(cam);
  }
  return rig;
}

Rig RoomRig() {
  Rig rig;
  const double eyes[8][2] = {{-2400, -1900}, {0, -1950}, {2400, -1900}, {2450, 0},
                             {2400, 1900},   {0, 1950},  {-2400, 1900}, {-2450, 0}};
  for (int k = 0; k < 8; ++k) {
    Camera cam;
    cam.camera_id = CameraId(k);
    cam.model_id = CameraModelId::kOpenCV;
    cam.width = 1280;
    cam.height = 1024;
    cam.params = {1100,
                  1100.5,
                  639.5 + 2.0 * (k % 3) - 2,
                  511.5 - 1.5 * (k % 4) + 2,
                  -0.06 - 0.005 * k,
                  0.03,
                  1e-4,
                  -1e-4,
                  0.0};
    const Eigen::Vector3d eye(eyes[k][0], eyes[k][1], 2500);
    cam.cam_from_world = LookAt(eye, Eigen::Vector3d(0, 0, 900), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(cam);
  }
  return rig;
}

Rig PaperRig() {
  Rig rig;
  // Small per-camera differences, so no two cameras are identical.
  const double dcx[] = {3.1, -2.4, 1.7, -4.2}, dcy[] = {-1.8, 2.6, -3.3, 1.2};
  const double k1[] = {-0.08, -0.07, -0.09, -0.075}, k2[] = {0.05, 0.04, 0.06, 0.045};
  const double p1[] = {4e-4, -3e-4, 2e-4, -1e-4}, p2[] = {-2e-4, 1e-4, 3e-4, -4e-4};
  for (int k = 0; k < 4; ++k) {
    Camera cam;
    cam.camera_id = CameraId(k);
    cam.model_id = CameraModelId::kOpenCV;
    cam.width = 640;
    cam.height = 480;
    cam.params = {kPaperFocalPx,
                  kPaperFocalPx * 1.0004,
                  319.5 + dcx[k],
                  239.5 + dcy[k],
                  k1[k],
                  k2[k],
                  p1[k],
                  p2[k],
                  0.0};
    const double az = (45 + 90 * k) * kDeg, el = kPaperElevationDeg * kDeg;
    const Eigen::Vector3d eye =
        kPaperDistanceMm *
        Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    cam.cam_from_world = LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    rig.cameras.push_back(cam);
  }
  return rig;
}

// The sliding-sphere probe (sim/probe_parts.h): the papers' 20 mm sphere slid over the
// part in strokes along x, 5 mm apart, at 20 mm/s (a hand-guided pace), zig-zag.
Scenario ProbeScenario(const ProbePart& part) {
  Scenario s = PaperBase(part.name);
  SphereBody body = PaperBody(1);
  const double r = body.radius_mm, h = part.half_size_mm, spacing = 5;
  Trajectory& tr = body.trajectory;
  tr.type = Trajectory::Type::kPolyline;
  tr.speed_mm_per_s = 20;
  bool forward = true;
  for (double y = -h; y <= h + 1e-9; y += spacing, forward = !forward) {
    const std::vector<Eigen::Vector3d> stroke =
        part.Stroke(y, forward ? -h : h, forward ? h : -h, r, 0.5);
    tr.waypoints_mm.insert(tr.waypoints_mm.end(), stroke.begin(), stroke.end());
  }
  tr.Prepare();
  s.duration_s = tr.Duration();
  s.bodies.push_back(body);
  return s;
}

std::vector<std::string> BuiltinScenarioNames() {
  std::vector<std::string> names;
  for (const char* m : kPaperMotions) {
    for (int n : {1, 3}) names.push_back(std::string("paper-") + m + "-" + std::to_string(n));
  }
  for (const char* n : {"paper-board", "crossing-12", "occlusion-3", "fast-3", "body-wand-fast",
                        "drone-crossing-2", "body-occluded-1"})
    names.push_back(n);
  for (const std::string& n : ProbePartNames()) names.push_back(n);
  for (const std::string& n : StylusScenarioNames()) names.push_back(n);
  for (const char* n : {"room-wand-8", "room-wand2-8", "room-lframe-8", "room-markers-8"})
    names.push_back(n);
  names.push_back("ball-far-3");
  names.push_back("studio-8");
  return names;
}

Result<Scenario> BuiltinScenario(const std::string& name) {
  for (const char* m : kPaperMotions) {
    for (int n : {1, 3}) {
      if (name == std::string("paper-") + m + "-" + std::to_string(n)) {
        return PaperMotionScenario(m, n);
      }
    }
  }
  if (name == "paper-board") return PaperBoard();
  if (name == "crossing-12") return Crossing12();
  if (name == "occlusion-3") return Occlusion3();
  if (name == "fast-3") return Fast3();
  if (name == "body-wand-fast") return BodyWandFast();
  if (name == "drone-crossing-2") return DroneCrossing2();
  if (name == "body-occluded-1") return BodyOccluded1();
  if (name.rfind("probe-", 0) == 0) {
    Result<ProbePart> part = ProbePartByName(name);
    if (part.ok()) return ProbeScenario(*part);
  }
  if (name.rfind("stylus-", 0) == 0) {
    Result<StylusScenario> st = BuildStylusScenario(name);
    if (st.ok()) return st->scenario;
  }
  if (name == "room-wand-8") return RoomWand8();
  if (name == "room-wand2-8") return RoomWand2Markers8();
  if (name == "room-lframe-8") return RoomLFrame8();
  if (name == "room-markers-8") return RoomMarkers8();
  if (name == "ball-far-3") return BallFar3();
  if (name == "studio-8") return Studio8();
  std::ostringstream os;
  os << "unknown built-in scenario '" << name << "' (";
  const std::vector<std::string> names = BuiltinScenarioNames();
  for (size_t i = 0; i < names.size(); ++i) os << (i ? ", " : "") << names[i];
  os << ")";
  return Status::NotFound(os.str());
}

}  // namespace ocelli
