// Motions of the simulator: a rigid body's position over time (the papers' robot
// motions and a few more), and recorded marker trajectories replayed from a truth.csv.
//
// The papers' motions (Uttamang & Sangveraphunsiri, both papers, "Experiments"): a PA10
// arm moving the target(s)
//   - s-curve: along y, acceleration and deceleration 20 mm/s^2, cruise 40 mm/s, 300 mm;
//   - circles of radius 100 mm in the XY, YZ, ZX planes at 0.05 rad/s;
//   - helices of radius 100 mm, 200 mm along the axis (X, Y or Z), 0.05 rad/s, 2.5 mm/s.
// The papers' "s-curve velocity profile" is given only by its acceleration and cruise
// speed; we read it as the trapezoidal speed profile those two numbers define.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "ocelli/util/ids.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct Trajectory {
  enum class Type {
    kStatic,     // position_mm
    kLinear,     // start_mm + velocity_mm_per_s * t
    kSCurve,     // start_mm along direction: trapezoidal speed (accel, cruise, decel)
    kCircle,     // center_mm, radius_mm, plane, rad_per_s, phase_rad
    kHelix,      // center_mm, radius_mm, axis, rad_per_s, axial_mm_per_s, length_mm
    kLissajous,  // center_mm + amplitude_mm .* sin(rad_per_s3 .* t + phase3)
    kPolyline,   // waypoints_mm at speed_mm_per_s along the path (a probe's strokes)
    kBallistic,  // thrown from position_mm at velocity_mm_per_s, falls, bounces, comes to rest
  };
  Type type = Type::kStatic;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // kStatic; start for kLinear/kSCurve
  Eigen::Vector3d velocity_mm_per_s = Eigen::Vector3d::Zero();  // kLinear
  Eigen::Vector3d direction = Eigen::Vector3d::UnitY();         // kSCurve (normalised on use)
  double distance_mm = 300;                                     // kSCurve
  double cruise_mm_per_s = 40;                                  // kSCurve
  double accel_mm_per_s2 = 20;                                  // kSCurve (accel = decel)
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();          // kCircle, kHelix, kLissajous
  double radius_mm = 100;                                       // kCircle, kHelix
  // kCircle: the plane "xy", "yz" or "zx"; the angle runs from the first axis to the
  // second (xy: (r cos a, r sin a, 0); yz: (0, r cos a, r sin a); zx: (r sin a, 0, r cos a)).
  // kHelix: "x", "y" or "z", the axis; the circle lies in the two following axes in
  // cyclic order (z: xy, x: yz, y: zx) and the axial coordinate runs from -length/2 to
  // +length/2 about center_mm.
  std::string plane = "xy";
  double rad_per_s = 0.05;                                 // kCircle, kHelix
  double phase_rad = 0;                                    // kCircle, kHelix
  double axial_mm_per_s = 2.5;                             // kHelix
  double length_mm = 200;                                  // kHelix
  Eigen::Vector3d amplitude_mm = Eigen::Vector3d::Zero();  // kLissajous
  Eigen::Vector3d rad_per_s3 = Eigen::Vector3d::Zero();    // kLissajous
  Eigen::Vector3d phase3_rad = Eigen::Vector3d::Zero();    // kLissajous
  std::vector<Eigen::Vector3d> waypoints_mm;               // kPolyline, at least 2
  double speed_mm_per_s = 20;                              // kPolyline
  // kBallistic: gravity along -z; the centre touches the floor at z = floor_z_mm (the
  // floor's height plus the ball's radius). A bounce keeps `restitution` of the vertical
  // speed and `bounce_friction` of the horizontal; a bounce slower than rest_mm_per_s
  // leaves the ball lying where it landed. No air drag.
  double gravity_mm_per_s2 = 9810;
  double floor_z_mm = 0;
  double restitution = 0.6;
  double bounce_friction = 0.85;
  double rest_mm_per_s = 300;
  // kPolyline: seconds resting at each waypoint (a stylus dwelling on a touch); empty:
  // none, else one per waypoint.
  std::vector<double> dwell_s;
  // kPolyline: the arc length at each waypoint and, with dwells, the time of arrival at
  // it (filled by Prepare(); empty until then).
  std::vector<double> arc_mm;
  std::vector<double> arrive_s;
  // Precomputes what PositionAt needs (the polyline's arc lengths). Called by the
  // scenario readers and builders; harmless for the other types.
  void Prepare();

  // Position at time t (s, from the start of the motion). Before 0 and after Duration()
  // the bounded motions (s-curve, helix) hold their end points.
  Eigen::Vector3d PositionAt(double t) const;
  // The motion's natural length in seconds: s-curve and helix their whole run, a circle
  // one turn, a polyline its length at its speed, a throw until the ball lies still,
  // static/linear/lissajous 0 (unbounded; the scenario says how long).
  double Duration() const;
  // kBallistic: the times of the bounces (s from the start of the motion).
  std::vector<double> BounceTimes() const;
  // "" if usable, else what is wrong.
  std::string Validate() const;
};

// Marker trajectories read from a CSV in the truth.csv format
// `frame,time_s,marker,x_mm,y_mm,z_mm` (a header line, then one row per marker and
// frame). Time stamps may be irregular; markers may come and go. A marker exists at time
// t when t lies between two of its samples in consecutive recorded frames (linear
// interpolation there) or equals one of its samples; across a recorded frame where it is
// missing it is gone.
class RecordedMotion {
 public:
  struct Sample {
    double time_s;
    Eigen::Vector3d p_mm;
    int64_t frame_ordinal;  // index of the row's frame among the file's distinct frames
  };

  // Errors name the file and line: "walk.csv:17: expected 6 fields, got 5".
  static Result<RecordedMotion> Load(const std::string& path);
  static Result<RecordedMotion> Parse(const std::string& text, const std::string& name);

  double start_time_s() const { return start_time_s_; }
  double end_time_s() const { return end_time_s_; }
  std::vector<MarkerId> Markers() const;
  // Position of `marker` at time t; false if the marker is absent then.
  bool PositionAt(MarkerId marker, double t, Eigen::Vector3d* p_mm) const;

 private:
  std::map<MarkerId, std::vector<Sample>> samples_;  // sorted by time
  double start_time_s_ = 0;
  double end_time_s_ = 0;
};

}  // namespace ocelli
