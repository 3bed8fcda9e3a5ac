#include "ocelli/sim/stylus_scenarios.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180.0;
// 16 mm spheres like the other built-in bodies; all six distances at least 10 mm apart,
// so the design is neither symmetric nor like the others (bodies/body_definition.h).
constexpr double kMarkerRadiusMm = 8;
constexpr double kTipRadiusMm = 3;
constexpr double kTouchSpeedMmPerS = 40;
constexpr double kApproachMm = 6;
constexpr double kDwellS = 0.8;

StylusTruth StylusDesign() {
  StylusTruth t;
  t.markers_in_body_mm = {{0, 0, 0}, {-60, 25, 35}, {35, 5, 20}, {45, 30, 65}};
  t.tip_in_body_mm = Eigen::Vector3d(0, 0, -120);
  t.tip_radius_mm = kTipRadiusMm;
  return t;
}

Scenario StylusBase(const std::string& name, const StylusTruth& t, SphereBody* body) {
  Scenario s;
  s.name = "builtin:" + name;
  s.rig = PaperRig();
  s.fps = 30;
  s.render.appearance = Appearance::kRetroReflective;
  s.render.noise_sigma = 1.0;
  body->name = t.body;
  body->radius_mm = kMarkerRadiusMm;
  body->offsets_mm = t.markers_in_body_mm;
  for (size_t i = 0; i < t.markers_in_body_mm.size(); ++i)
    body->markers.push_back(MarkerId(static_cast<int64_t>(i)));
  body->trajectory_point_in_body_mm = t.tip_in_body_mm;
  return s;
}

StylusScenario Pivot() {
  StylusScenario out;
  StylusTruth& t = out.truth;
  t = StylusDesign();
  t.pivot_in_world_mm = Eigen::Vector3d(20, -10, -70);
  SphereBody body;
  out.scenario = StylusBase("stylus-pivot", t, &body);
  body.trajectory.type = Trajectory::Type::kStatic;
  body.trajectory.position_mm = t.pivot_in_world_mm;
  body.world_from_body0 =
      Eigen::Quaterniond(Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitX()));
  body.spin_axis = Eigen::Vector3d::UnitZ();
  body.spin_rad_per_s = 0.6;
  body.wobble_axis_in_body = Eigen::Vector3d(0.3, 1, 0).normalized();
  body.wobble_amplitude_rad = 25 * kDeg;
  body.wobble_rad_per_s = 2.0;
  out.scenario.bodies.push_back(body);
  out.scenario.duration_s = 10;
  return out;
}

// Touches at the tip centres `tips` with outward normals `normals`: approach from
// kApproachMm out along the normal, dwell, leave the same way, on to the next.
void TouchPath(const std::vector<Eigen::Vector3d>& tips,
               const std::vector<Eigen::Vector3d>& normals, SphereBody* body, StylusTruth* t) {
  Trajectory& tr = body->trajectory;
  tr.type = Trajectory::Type::kPolyline;
  tr.speed_mm_per_s = kTouchSpeedMmPerS;
  for (size_t k = 0; k < tips.size(); ++k) {
    const Eigen::Vector3d above = tips[k] + kApproachMm * normals[k];
    for (const auto& [p, dwell] :
         {std::pair{above, 0.0}, std::pair{tips[k], kDwellS}, std::pair{above, 0.0}}) {
      tr.waypoints_mm.push_back(p);
      tr.dwell_s.push_back(dwell);
    }
  }
  tr.Prepare();
  for (size_t k = 0; k < tips.size(); ++k) {
    const double arrive = tr.arrive_s[3 * k + 1];
    t->dwells_s.push_back({arrive, arrive + kDwellS});
  }
  t->touch_tips_mm = tips;
}

StylusScenario Sphere50() {
  StylusScenario out;
  StylusTruth& t = out.truth;
  t = StylusDesign();
  t.artefact = "sphere";
  t.artefact_point_mm = Eigen::Vector3d(10, 5, -80);
  t.artefact_radius_mm = 25;  // 50 mm diameter
  SphereBody body;
  out.scenario = StylusBase("stylus-sphere-50", t, &body);
  std::vector<Eigen::Vector3d> tips, normals;
  auto add = [&](double polar_deg, double az_deg) {
    const double p = polar_deg * kDeg, a = az_deg * kDeg;
    const Eigen::Vector3d n(std::sin(p) * std::cos(a), std::sin(p) * std::sin(a), std::cos(p));
    normals.push_back(n);
    tips.push_back(t.artefact_point_mm + (t.artefact_radius_mm + t.tip_radius_mm) * n);
  };
  add(0, 0);
  for (int k = 0; k < 5; ++k) add(30, 72.0 * k);
  for (int k = 0; k < 6; ++k) add(55, 300 - 60.0 * k);
  TouchPath(tips, normals, &body, &t);
  body.world_from_body0 =
      Eigen::Quaterniond(Eigen::AngleAxisd(15 * kDeg, Eigen::Vector3d::UnitX()));
  body.spin_axis = Eigen::Vector3d::UnitZ();
  body.spin_rad_per_s = 0.3;
  out.scenario.duration_s = body.trajectory.Duration();
  out.scenario.bodies.push_back(body);
  return out;
}

StylusScenario Plane() {
  StylusScenario out;
  StylusTruth& t = out.truth;
  t = StylusDesign();
  t.artefact = "plane";
  t.artefact_point_mm = Eigen::Vector3d(0, 0, -80);
  const Eigen::Matrix3d R(Eigen::AngleAxisd(10 * kDeg, Eigen::Vector3d::UnitX()));
  t.artefact_normal = R * Eigen::Vector3d::UnitZ();
  SphereBody body;
  out.scenario = StylusBase("stylus-plane", t, &body);
  std::vector<Eigen::Vector3d> tips, normals;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j) {
      const int jj = i == 0 ? -j : j;  // boustrophedon
      tips.push_back(t.artefact_point_mm + R * Eigen::Vector3d(40.0 * i, 40.0 * jj, 0) +
                     t.tip_radius_mm * t.artefact_normal);
      normals.push_back(t.artefact_normal);
    }
  TouchPath(tips, normals, &body, &t);
  body.world_from_body0 =
      Eigen::Quaterniond(Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitX()));
  body.spin_axis = Eigen::Vector3d::UnitZ();
  body.spin_rad_per_s = 0.3;
  out.scenario.duration_s = body.trajectory.Duration();
  out.scenario.bodies.push_back(body);
  return out;
}

StylusScenario Cylinder40() {
  StylusScenario out;
  StylusTruth& t = out.truth;
  t = StylusDesign();
  t.artefact = "cylinder";
  t.artefact_point_mm = Eigen::Vector3d(0, 10, -90);
  t.artefact_normal = Eigen::Vector3d::UnitX();  // the axis
  t.artefact_radius_mm = 20;                     // 40 mm diameter
  SphereBody body;
  out.scenario = StylusBase("stylus-cylinder-40", t, &body);
  std::vector<Eigen::Vector3d> tips, normals;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 5; ++j) {
      const double ang = (i % 2 ? 60 - 30.0 * j : -60 + 30.0 * j) * kDeg;  // from the top
      const Eigen::Vector3d n(0, std::sin(ang), std::cos(ang));
      normals.push_back(n);
      tips.push_back(t.artefact_point_mm + Eigen::Vector3d(-40 + 40.0 * i, 0, 0) +
                     (t.artefact_radius_mm + t.tip_radius_mm) * n);
    }
  TouchPath(tips, normals, &body, &t);
  body.world_from_body0 =
      Eigen::Quaterniond(Eigen::AngleAxisd(15 * kDeg, Eigen::Vector3d::UnitX()));
  body.spin_axis = Eigen::Vector3d::UnitZ();
  body.spin_rad_per_s = 0.3;
  out.scenario.duration_s = body.trajectory.Duration();
  out.scenario.bodies.push_back(body);
  return out;
}

}  // namespace

std::vector<std::string> StylusScenarioNames() {
  return {"stylus-pivot", "stylus-sphere-50", "stylus-plane", "stylus-cylinder-40"};
}

Result<StylusScenario> BuildStylusScenario(const std::string& name) {
  if (name == "stylus-pivot") return Pivot();
  if (name == "stylus-sphere-50") return Sphere50();
  if (name == "stylus-plane") return Plane();
  if (name == "stylus-cylinder-40") return Cylinder40();
  return Status::NotFound("no stylus scenario '" + name + "'");
}

}  // namespace ocelli
