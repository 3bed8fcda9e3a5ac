#include "ocelli/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

// Distance along the s-curve after t seconds: accelerate to the cruise speed, cruise,
// decelerate to rest at distance_mm; a triangle profile when the run is too short to
// reach cruise speed.
double SCurveDistance(const Trajectory& tr, double t) {
  const double a = tr.accel_mm_per_s2, d = tr.distance_mm;
  double v = tr.cruise_mm_per_s;
  double ta = v / a;
  if (a * ta * ta > d) {  // never reaches cruise speed
    ta = std::sqrt(d / a);
    v = a * ta;
  }
  const double da = 0.5 * a * ta * ta;
  const double tc = (d - 2 * da) / v;
  const double total = 2 * ta + tc;
  if (t <= 0) return 0;
  if (t >= total) return d;
  if (t < ta) return 0.5 * a * t * t;
  if (t < ta + tc) return da + v * (t - ta);
  const double td = total - t;
  return d - 0.5 * a * td * td;
}

// The two in-plane axes (first, second) of a circle plane, or of the plane normal to a
// helix axis, and the axis itself.
bool PlaneAxes(const std::string& plane, int* first, int* second) {
  if (plane == "xy") {
    *first = 0;
    *second = 1;
    return true;
  }
  if (plane == "yz") {
    *first = 1;
    *second = 2;
    return true;
  }
  if (plane == "zx") {
    *first = 2;
    *second = 0;
    return true;
  }
  return false;
}

bool HelixAxes(const std::string& axis, int* ax, int* first, int* second) {
  if (axis == "z") {
    *ax = 2;
    *first = 0;
    *second = 1;
    return true;
  }
  if (axis == "x") {
    *ax = 0;
    *first = 1;
    *second = 2;
    return true;
  }
  if (axis == "y") {
    *ax = 1;
    *first = 2;
    *second = 0;
    return true;
  }
  return false;
}

// A throw's flights between bounces: each starts at t0 from p0 with velocity v0.
struct BallisticFlight {
  double t0;
  Eigen::Vector3d p0, v0;
  bool at_rest = false;  // the ball lies at p0 from t0 on
};
constexpr int kMaxBounces = 64;

// The flights of a throw; the last one ends with the ball at rest (v0 = 0).
std::vector<BallisticFlight> BallisticFlights(const Trajectory& tr) {
  std::vector<BallisticFlight> flights;
  const double g = tr.gravity_mm_per_s2;
  BallisticFlight f{0.0, tr.position_mm, tr.velocity_mm_per_s};
  f.p0.z() = std::max(f.p0.z(), tr.floor_z_mm);
  for (int bounce = 0; bounce <= kMaxBounces; ++bounce) {
    flights.push_back(f);
    if (f.at_rest) break;
    // Time to the floor: z0 + vz t - g t^2 / 2 = floor.
    const double h = f.p0.z() - tr.floor_z_mm, vz = f.v0.z();
    const double dt = (vz + std::sqrt(vz * vz + 2 * g * h)) / g;
    BallisticFlight next;
    next.t0 = f.t0 + dt;
    next.p0 = f.p0 + f.v0 * dt;
    next.p0.z() = tr.floor_z_mm;
    const double vz_hit = vz - g * dt;
    next.v0 = Eigen::Vector3d(f.v0.x() * tr.bounce_friction, f.v0.y() * tr.bounce_friction,
                              -vz_hit * tr.restitution);
    if (next.v0.z() < tr.rest_mm_per_s || bounce == kMaxBounces) {
      next.v0.setZero();
      next.at_rest = true;
    }
    f = next;
  }
  return flights;
}

}  // namespace

std::vector<double> Trajectory::BounceTimes() const {
  std::vector<double> out;
  if (type != Type::kBallistic) return out;
  const std::vector<BallisticFlight> flights = BallisticFlights(*this);
  for (size_t i = 1; i < flights.size(); ++i) out.push_back(flights[i].t0);
  return out;
}

Eigen::Vector3d Trajectory::PositionAt(double t) const {
  switch (type) {
    case Type::kStatic:
      return position_mm;
    case Type::kLinear:
      return position_mm + velocity_mm_per_s * t;
    case Type::kSCurve:
      return position_mm + direction.normalized() * SCurveDistance(*this, t);
    case Type::kCircle: {
      int a = 0, b = 1;
      PlaneAxes(plane, &a, &b);
      const double ang = rad_per_s * t + phase_rad;
      Eigen::Vector3d p = center_mm;
      p[a] += radius_mm * std::cos(ang);
      p[b] += radius_mm * std::sin(ang);
      return p;
    }
    case Type::kHelix: {
      int ax = 2, a = 0, b = 1;
      HelixAxes(plane, &ax, &a, &b);
      const double tt = std::clamp(t, 0.0, Duration());
      const double ang = rad_per_s * tt + phase_rad;
      Eigen::Vector3d p = center_mm;
      p[a] += radius_mm * std::cos(ang);
      p[b] += radius_mm * std::sin(ang);
      p[ax] += -0.5 * length_mm + axial_mm_per_s * tt;
      return p;
    }
    case Type::kLissajous: {
      Eigen::Vector3d p = center_mm;
      for (int k = 0; k < 3; ++k)
        p[k] += amplitude_mm[k] * std::sin(rad_per_s3[k] * t + phase3_rad[k]);
      return p;
    }
    case Type::kPolyline: {
      if (waypoints_mm.empty()) return position_mm;
      if (arc_mm.size() != waypoints_mm.size()) return waypoints_mm.front();  // not prepared
      if (!dwell_s.empty() && arrive_s.size() == waypoints_mm.size()) {
        if (t <= 0) return waypoints_mm.front();
        // The last waypoint arrived at by t; resting there, or on the way to the next.
        const size_t i =
            std::upper_bound(arrive_s.begin(), arrive_s.end(), t) - arrive_s.begin() - 1;
        const double left = arrive_s[i] + dwell_s[i];
        if (i + 1 >= waypoints_mm.size() || t <= left) return waypoints_mm[i];
        const double travel = arrive_s[i + 1] - left;
        const double f = travel > 0 ? std::clamp((t - left) / travel, 0.0, 1.0) : 1.0;
        return waypoints_mm[i] + f * (waypoints_mm[i + 1] - waypoints_mm[i]);
      }
      const double s = std::clamp(t * speed_mm_per_s, 0.0, arc_mm.back());
      const size_t i = std::upper_bound(arc_mm.begin(), arc_mm.end(), s) - arc_mm.begin();
      if (i == 0) return waypoints_mm.front();
      if (i >= arc_mm.size()) return waypoints_mm.back();
      const double len = arc_mm[i] - arc_mm[i - 1];
      const double f = len > 0 ? (s - arc_mm[i - 1]) / len : 0.0;
      return waypoints_mm[i - 1] + f * (waypoints_mm[i] - waypoints_mm[i - 1]);
    }
    case Type::kBallistic: {
      const std::vector<BallisticFlight> flights = BallisticFlights(*this);
      const double tt = std::max(t, 0.0);
      size_t i = 0;
      while (i + 1 < flights.size() && flights[i + 1].t0 <= tt) ++i;
      const BallisticFlight& f = flights[i];
      if (f.at_rest) return f.p0;
      const double dt = tt - f.t0;
      Eigen::Vector3d p = f.p0 + f.v0 * dt;
      p.z() -= 0.5 * gravity_mm_per_s2 * dt * dt;
      return p;
    }
  }
  return position_mm;
}

void Trajectory::Prepare() {
  if (type != Type::kPolyline) return;
  arc_mm.assign(waypoints_mm.size(), 0.0);
  for (size_t i = 1; i < waypoints_mm.size(); ++i)
    arc_mm[i] = arc_mm[i - 1] + (waypoints_mm[i] - waypoints_mm[i - 1]).norm();
  arrive_s.clear();
  if (dwell_s.size() != waypoints_mm.size() || !(speed_mm_per_s > 0)) return;
  arrive_s.assign(waypoints_mm.size(), 0.0);
  for (size_t i = 1; i < waypoints_mm.size(); ++i)
    arrive_s[i] = arrive_s[i - 1] + dwell_s[i - 1] + (arc_mm[i] - arc_mm[i - 1]) / speed_mm_per_s;
}

double Trajectory::Duration() const {
  switch (type) {
    case Type::kSCurve: {
      double v = cruise_mm_per_s, ta = v / accel_mm_per_s2;
      if (accel_mm_per_s2 * ta * ta > distance_mm) {
        ta = std::sqrt(distance_mm / accel_mm_per_s2);
        v = accel_mm_per_s2 * ta;
      }
      return 2 * ta + (distance_mm - accel_mm_per_s2 * ta * ta) / v;
    }
    case Type::kCircle:
      return 2 * M_PI / std::abs(rad_per_s);
    case Type::kHelix:
      return length_mm / std::abs(axial_mm_per_s);
    case Type::kPolyline:
      if (!arrive_s.empty()) return arrive_s.back() + dwell_s.back();
      return arc_mm.empty() || !(speed_mm_per_s > 0) ? 0.0 : arc_mm.back() / speed_mm_per_s;
    case Type::kBallistic:
      return Validate().empty() ? BallisticFlights(*this).back().t0 : 0.0;
    default:
      return 0;
  }
}

std::string Trajectory::Validate() const {
  auto finite = [](const Eigen::Vector3d& v) { return v.allFinite(); };
  if (!finite(position_mm) || !finite(velocity_mm_per_s) || !finite(center_mm) ||
      !finite(amplitude_mm) || !finite(rad_per_s3) || !finite(phase3_rad)) {
    return "vectors must be finite";
  }
  int a, b, c;
  switch (type) {
    case Type::kSCurve:
      if (!(direction.norm() > 1e-12)) return "direction must be non-zero";
      if (!(distance_mm > 0)) return "distance_mm must be > 0";
      if (!(cruise_mm_per_s > 0)) return "cruise_mm_per_s must be > 0";
      if (!(accel_mm_per_s2 > 0)) return "accel_mm_per_s2 must be > 0";
      break;
    case Type::kCircle:
      if (!PlaneAxes(plane, &a, &b)) return "plane must be xy, yz or zx, got '" + plane + "'";
      if (!(radius_mm >= 0)) return "radius_mm must be >= 0";
      if (!(std::abs(rad_per_s) > 0) || !std::isfinite(rad_per_s))
        return "rad_per_s must be non-zero";
      break;
    case Type::kHelix:
      if (!HelixAxes(plane, &a, &b, &c)) return "axis must be x, y or z, got '" + plane + "'";
      if (!(radius_mm >= 0)) return "radius_mm must be >= 0";
      if (!(length_mm > 0)) return "length_mm must be > 0";
      if (!(std::abs(axial_mm_per_s) > 0) || !std::isfinite(axial_mm_per_s)) {
        return "axial_mm_per_s must be non-zero";
      }
      if (!std::isfinite(rad_per_s)) return "rad_per_s must be finite";
      break;
    case Type::kPolyline:
      if (waypoints_mm.size() < 2) return "a polyline needs at least 2 waypoints";
      for (const Eigen::Vector3d& w : waypoints_mm)
        if (!w.allFinite()) return "waypoints must be finite";
      if (!(speed_mm_per_s > 0) || !std::isfinite(speed_mm_per_s))
        return "speed_mm_per_s must be > 0";
      if (!dwell_s.empty() && dwell_s.size() != waypoints_mm.size())
        return "dwell_s needs one value per waypoint";
      for (double d : dwell_s)
        if (!(d >= 0) || !std::isfinite(d)) return "dwell_s must be >= 0";
      break;
    case Type::kBallistic:
      if (!(gravity_mm_per_s2 > 0) || !std::isfinite(gravity_mm_per_s2))
        return "gravity_mm_per_s2 must be > 0";
      if (!std::isfinite(floor_z_mm)) return "floor_z_mm must be finite";
      if (!(position_mm.z() >= floor_z_mm)) return "the throw starts below the floor";
      if (!(restitution >= 0 && restitution < 1)) return "restitution must be in [0, 1)";
      if (!(bounce_friction >= 0 && bounce_friction <= 1))
        return "bounce_friction must be in [0, 1]";
      if (!(rest_mm_per_s > 0) || !std::isfinite(rest_mm_per_s)) return "rest_mm_per_s must be > 0";
      break;
    default:
      break;
  }
  return "";
}

Result<RecordedMotion> RecordedMotion::Load(const std::string& path) {
  std::string text;
  if (!ReadTextFile(path, &text)) return Status::NotFound(path + ": cannot read the motion CSV");
  return Parse(text, path);
}

Result<RecordedMotion> RecordedMotion::Parse(const std::string& text, const std::string& name) {
  RecordedMotion motion;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  std::map<int64_t, double> frame_times;
  struct Row {
    int64_t frame;
    double t;
    MarkerId marker;
    Eigen::Vector3d p;
  };
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string trimmed = Trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    const std::vector<std::string> f = Split(trimmed, ',');
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    if (!header_seen) {
      header_seen = true;
      if (f.size() >= 6 && Trim(f[0]) == "frame") {
        const char* want[] = {"frame", "time_s", "marker", "x_mm", "y_mm", "z_mm"};
        for (int k = 0; k < 6; ++k) {
          if (Trim(f[k]) != want[k]) {
            return Status::InvalidArgument(where + "header column " + std::to_string(k + 1) +
                                           " must be '" + want[k] + "', got '" + Trim(f[k]) + "'");
          }
        }
        continue;
      }
      return Status::InvalidArgument(where + "missing header 'frame,time_s,marker,x_mm,y_mm,z_mm'");
    }
    if (f.size() != 6) {
      return Status::InvalidArgument(where + "expected 6 fields, got " + std::to_string(f.size()));
    }
    Row r;
    try {
      size_t pos = 0;
      r.frame = std::stoll(f[0], &pos);
      r.t = std::stod(f[1]);
      r.marker = MarkerId(std::stoll(f[2]));
      r.p = Eigen::Vector3d(std::stod(f[3]), std::stod(f[4]), std::stod(f[5]));
    } catch (const std::exception&) {
      return Status::InvalidArgument(where + "a field is not a number");
    }
    if (!std::isfinite(r.t) || !r.p.allFinite()) {
      return Status::InvalidArgument(where + "time_s and coordinates must be finite");
    }
    if (!r.marker.valid() || r.marker.value < 0) {
      return Status::InvalidArgument(where + "marker must be >= 0");
    }
    auto [it, inserted] = frame_times.emplace(r.frame, r.t);
    if (!inserted && std::abs(it->second - r.t) > 1e-9) {
      return Status::InvalidArgument(where + "frame " + std::to_string(r.frame) +
                                     " has two different time_s values");
    }
    rows.push_back(r);
  }
  if (rows.empty()) return Status::InvalidArgument(name + ": no samples");
  // Frames in time order; times must increase with the frame order.
  std::vector<std::pair<double, int64_t>> order;
  for (const auto& [frame, t] : frame_times) order.emplace_back(t, frame);
  std::sort(order.begin(), order.end());
  for (size_t i = 1; i < order.size(); ++i) {
    if (order[i].first == order[i - 1].first) {
      return Status::InvalidArgument(name + ": frames " + std::to_string(order[i - 1].second) +
                                     " and " + std::to_string(order[i].second) +
                                     " have the same time_s");
    }
  }
  std::map<int64_t, int64_t> ordinal;
  for (size_t i = 0; i < order.size(); ++i) ordinal[order[i].second] = static_cast<int64_t>(i);
  for (const Row& r : rows) {
    motion.samples_[r.marker].push_back({r.t, r.p, ordinal[r.frame]});
  }
  for (auto& [marker, s] : motion.samples_) {
    std::sort(s.begin(), s.end(),
              [](const Sample& a, const Sample& b) { return a.time_s < b.time_s; });
    for (size_t i = 1; i < s.size(); ++i) {
      if (s[i].frame_ordinal == s[i - 1].frame_ordinal) {
        return Status::InvalidArgument(name + ": marker " + std::to_string(marker.value) +
                                       " appears twice in one frame");
      }
    }
  }
  motion.start_time_s_ = order.front().first;
  motion.end_time_s_ = order.back().first;
  return motion;
}

std::vector<MarkerId> RecordedMotion::Markers() const {
  std::vector<MarkerId> out;
  for (const auto& [m, s] : samples_) out.push_back(m);
  return out;
}

bool RecordedMotion::PositionAt(MarkerId marker, double t, Eigen::Vector3d* p_mm) const {
  auto it = samples_.find(marker);
  if (it == samples_.end()) return false;
  const std::vector<Sample>& s = it->second;
  // First sample with time > t.
  auto hi = std::upper_bound(s.begin(), s.end(), t,
                             [](double tt, const Sample& x) { return tt < x.time_s; });
  if (hi == s.begin()) return false;
  const Sample& a = *(hi - 1);
  if (std::abs(a.time_s - t) <= 1e-9) {
    *p_mm = a.p_mm;
    return true;
  }
  if (hi == s.end()) return false;
  const Sample& b = *hi;
  if (b.frame_ordinal != a.frame_ordinal + 1) return false;  // gone in between
  const double w = (t - a.time_s) / (b.time_s - a.time_s);
  *p_mm = (1 - w) * a.p_mm + w * b.p_mm;
  return true;
}

}  // namespace ocelli
