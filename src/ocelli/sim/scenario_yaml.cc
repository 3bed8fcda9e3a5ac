// Scenario YAML (docs/scenario-format.md). Every error names the file, the line and the
// key path, e.g. "walk.yaml:14: bodies[0].trajectory.radius_mm: expected a number".
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "ocelli/io/yaml_reader.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/string_util.h"

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180.0;

class Parser : public YamlReader {
 public:
  Parser(std::string name, std::string base_dir)
      : YamlReader(std::move(name)), base_dir_(std::move(base_dir)) {}

  // rotation_deg: [rx, ry, rz], applied about the fixed axes x, then y, then z.
  void RotationDeg(const YAML::Node& map, const std::string& path, const char* key,
                   Eigen::Quaterniond* out) {
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    if (!Has(map, key)) return;
    GetVec3(map, path, key, &r, true);
    *out = Eigen::Quaterniond(Eigen::AngleAxisd(r.z() * kDeg, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(r.y() * kDeg, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(r.x() * kDeg, Eigen::Vector3d::UnitX()));
  }

  std::string Resolve(const std::string& p) const {
    namespace fs = std::filesystem;
    if (p.empty() || fs::path(p).is_absolute() || base_dir_.empty()) return p;
    return (fs::path(base_dir_) / p).string();
  }

  void Trajectory(const YAML::Node& n, const std::string& path, ocelli::Trajectory* tr) {
    if (!ok()) return;
    if (!n.IsMap()) return Fail(n, path, "expected a mapping");
    std::string type;
    Get(n, path, "type", &type, true);
    if (!ok()) return;
    using T = ocelli::Trajectory::Type;
    if (type == "static") {
      if (!CheckKeys(n, path, {"type", "position_mm"})) return;
      tr->type = T::kStatic;
      GetVec3(n, path, "position_mm", &tr->position_mm, true);
    } else if (type == "linear") {
      if (!CheckKeys(n, path, {"type", "start_mm", "velocity_mm_per_s"})) return;
      tr->type = T::kLinear;
      GetVec3(n, path, "start_mm", &tr->position_mm, true);
      GetVec3(n, path, "velocity_mm_per_s", &tr->velocity_mm_per_s, true);
    } else if (type == "scurve") {
      if (!CheckKeys(n, path,
                     {"type", "start_mm", "direction", "distance_mm", "cruise_mm_per_s",
                      "accel_mm_per_s2"})) {
        return;
      }
      tr->type = T::kSCurve;
      GetVec3(n, path, "start_mm", &tr->position_mm, true);
      GetVec3(n, path, "direction", &tr->direction, true);
      Get(n, path, "distance_mm", &tr->distance_mm, true);
      Get(n, path, "cruise_mm_per_s", &tr->cruise_mm_per_s, true);
      Get(n, path, "accel_mm_per_s2", &tr->accel_mm_per_s2, true);
    } else if (type == "circle") {
      if (!CheckKeys(n, path,
                     {"type", "center_mm", "radius_mm", "plane", "rad_per_s", "phase_rad"}))
        return;
      tr->type = T::kCircle;
      GetVec3(n, path, "center_mm", &tr->center_mm, false);
      Get(n, path, "radius_mm", &tr->radius_mm, true);
      Get(n, path, "plane", &tr->plane, true);
      Get(n, path, "rad_per_s", &tr->rad_per_s, true);
      Get(n, path, "phase_rad", &tr->phase_rad, false);
    } else if (type == "helix") {
      if (!CheckKeys(n, path,
                     {"type", "center_mm", "radius_mm", "axis", "rad_per_s", "phase_rad",
                      "axial_mm_per_s", "length_mm"})) {
        return;
      }
      tr->type = T::kHelix;
      GetVec3(n, path, "center_mm", &tr->center_mm, false);
      Get(n, path, "radius_mm", &tr->radius_mm, true);
      Get(n, path, "axis", &tr->plane, true);
      Get(n, path, "rad_per_s", &tr->rad_per_s, true);
      Get(n, path, "phase_rad", &tr->phase_rad, false);
      Get(n, path, "axial_mm_per_s", &tr->axial_mm_per_s, true);
      Get(n, path, "length_mm", &tr->length_mm, true);
    } else if (type == "lissajous") {
      if (!CheckKeys(n, path, {"type", "center_mm", "amplitude_mm", "rad_per_s", "phase_rad"}))
        return;
      tr->type = T::kLissajous;
      GetVec3(n, path, "center_mm", &tr->center_mm, false);
      GetVec3(n, path, "amplitude_mm", &tr->amplitude_mm, true);
      GetVec3(n, path, "rad_per_s", &tr->rad_per_s3, true);
      GetVec3(n, path, "phase_rad", &tr->phase3_rad, false);
    } else if (type == "polyline") {
      if (!CheckKeys(n, path, {"type", "waypoints_mm", "speed_mm_per_s", "dwell_s"})) return;
      tr->type = T::kPolyline;
      const YAML::Node w = n["waypoints_mm"];
      if (!w.IsDefined() || !w.IsSequence())
        return Fail(n, Join(path, "waypoints_mm"), "expected a list of [x, y, z]");
      for (size_t i = 0; i < w.size() && ok(); ++i) {
        Eigen::Vector3d v;
        Vec3FromNode(w[i], Join(path, "waypoints_mm") + "[" + std::to_string(i) + "]", &v);
        tr->waypoints_mm.push_back(v);
      }
      Get(n, path, "speed_mm_per_s", &tr->speed_mm_per_s, true);
      Get(n, path, "dwell_s", &tr->dwell_s, false);
      if (!ok()) return;
      tr->Prepare();
    } else if (type == "ballistic") {
      if (!CheckKeys(n, path,
                     {"type", "start_mm", "velocity_mm_per_s", "gravity_mm_per_s2", "floor_z_mm",
                      "restitution", "bounce_friction", "rest_mm_per_s"})) {
        return;
      }
      tr->type = T::kBallistic;
      GetVec3(n, path, "start_mm", &tr->position_mm, true);
      GetVec3(n, path, "velocity_mm_per_s", &tr->velocity_mm_per_s, true);
      Get(n, path, "gravity_mm_per_s2", &tr->gravity_mm_per_s2, false);
      Get(n, path, "floor_z_mm", &tr->floor_z_mm, false);
      Get(n, path, "restitution", &tr->restitution, false);
      Get(n, path, "bounce_friction", &tr->bounce_friction, false);
      Get(n, path, "rest_mm_per_s", &tr->rest_mm_per_s, false);
    } else {
      return Fail(n["type"], Join(path, "type"),
                  "unknown trajectory type '" + type +
                      "' (static, linear, scurve, circle, helix, lissajous, polyline, ballistic)");
    }
    if (!ok()) return;
    const std::string e = tr->Validate();
    if (!e.empty()) Fail(n, path, e);
  }

  void Body(const YAML::Node& n, const std::string& path, int64_t* next_marker, SphereBody* body) {
    if (!CheckKeys(n, path,
                   {"name", "radius_mm", "markers", "offsets_mm", "orientation_deg", "spin",
                    "wobble", "trajectory_point_mm", "time_offset_s", "trajectory",
                    "hide_one_marker_period_s", "present_s"})) {
      return;
    }
    if (Has(n, "present_s")) {
      const YAML::Node p = n["present_s"];
      if (!p.IsSequence() || p.size() != 2)
        return Fail(p, Join(path, "present_s"), "expected [from_s, until_s]");
      try {
        body->present_from_s = p[0].as<double>();
        body->present_until_s = p[1].as<double>();
      } catch (const YAML::Exception&) {
        return Fail(p, Join(path, "present_s"), "expected two numbers");
      }
      if (!(body->present_from_s < body->present_until_s))
        return Fail(p, Join(path, "present_s"), "the start must come before the end");
    }
    Get(n, path, "name", &body->name, false);
    Get(n, path, "hide_one_marker_period_s", &body->hide_one_marker_period_s, false);
    if (ok() && body->hide_one_marker_period_s < 0)
      Fail(n["hide_one_marker_period_s"], Join(path, "hide_one_marker_period_s"), "must be >= 0");
    Get(n, path, "radius_mm", &body->radius_mm, true);
    if (ok() && !(body->radius_mm > 0))
      Fail(n["radius_mm"], Join(path, "radius_mm"), "must be > 0");
    body->offsets_mm = {Eigen::Vector3d::Zero()};
    if (Has(n, "offsets_mm")) {
      const YAML::Node o = n["offsets_mm"];
      if (!o.IsSequence() || o.size() == 0)
        return Fail(o, Join(path, "offsets_mm"), "expected a list of [x, y, z]");
      body->offsets_mm.clear();
      for (size_t i = 0; i < o.size() && ok(); ++i) {
        Eigen::Vector3d v;
        Vec3FromNode(o[i], Join(path, "offsets_mm") + "[" + std::to_string(i) + "]", &v);
        body->offsets_mm.push_back(v);
      }
    }
    if (!ok()) return;
    if (Has(n, "markers")) {
      const YAML::Node m = n["markers"];
      if (!m.IsSequence() || m.size() != body->offsets_mm.size()) {
        return Fail(m, Join(path, "markers"),
                    "expected a list of " + std::to_string(body->offsets_mm.size()) +
                        " integer ids (one per offset)");
      }
      for (size_t i = 0; i < m.size(); ++i) {
        try {
          const int64_t id = m[i].as<int64_t>();
          if (id < 0) throw YAML::Exception(m.Mark(), "");
          body->markers.push_back(MarkerId(id));
          *next_marker = std::max(*next_marker, id + 1);
        } catch (const YAML::Exception&) {
          return Fail(m, Join(path, "markers"), "ids must be integers >= 0");
        }
      }
    } else {
      for (size_t i = 0; i < body->offsets_mm.size(); ++i)
        body->markers.push_back(MarkerId((*next_marker)++));
    }
    RotationDeg(n, path, "orientation_deg", &body->world_from_body0);
    Get(n, path, "time_offset_s", &body->time_offset_s, false);
    if (Has(n, "spin")) {
      const YAML::Node s = n["spin"];
      const std::string sp = Join(path, "spin");
      if (!CheckKeys(s, sp, {"axis", "rad_per_s"})) return;
      GetVec3(s, sp, "axis", &body->spin_axis, true);
      Get(s, sp, "rad_per_s", &body->spin_rad_per_s, true);
      if (ok() && body->spin_axis.norm() < 1e-12) Fail(s, Join(sp, "axis"), "must be non-zero");
    }
    if (Has(n, "wobble")) {
      const YAML::Node w = n["wobble"];
      const std::string wp = Join(path, "wobble");
      if (!CheckKeys(w, wp, {"axis", "amplitude_deg", "rad_per_s"})) return;
      GetVec3(w, wp, "axis", &body->wobble_axis_in_body, true);
      double deg = 0;
      Get(w, wp, "amplitude_deg", &deg, true);
      Get(w, wp, "rad_per_s", &body->wobble_rad_per_s, true);
      body->wobble_amplitude_rad = deg * M_PI / 180;
      if (ok() && body->wobble_axis_in_body.norm() < 1e-12)
        Fail(w, Join(wp, "axis"), "must be non-zero");
    }
    GetVec3(n, path, "trajectory_point_mm", &body->trajectory_point_in_body_mm, false);
    if (!ok()) return;
    if (!Has(n, "trajectory")) return Fail(n, Join(path, "trajectory"), "missing key");
    Trajectory(n["trajectory"], Join(path, "trajectory"), &body->trajectory);
  }

  void Render(const YAML::Node& n, const std::string& path, RenderOptions* r) {
    if (!CheckKeys(
            n, path,
            {"appearance", "noise_sigma", "supersamples_per_axis", "background", "foreground",
             "limb_darkening", "ambient", "occluder_grey", "exposure_s", "light_in_cam"})) {
      return;
    }
    std::string appearance;
    Get(n, path, "appearance", &appearance, false);
    if (appearance == "retro_reflective") {
      r->appearance = Appearance::kRetroReflective;
    } else if (appearance == "lit_ball") {
      r->appearance = Appearance::kLitBall;
    } else if (!appearance.empty()) {
      return Fail(n["appearance"], Join(path, "appearance"),
                  "unknown appearance '" + appearance + "' (retro_reflective, lit_ball)");
    }
    Get(n, path, "noise_sigma", &r->noise_sigma, false);
    int64_t ss = r->supersamples_per_axis;
    Get(n, path, "supersamples_per_axis", &ss, false);
    if (ok() && (ss < 1 || ss > 64)) {
      return Fail(n["supersamples_per_axis"], Join(path, "supersamples_per_axis"),
                  "must be in [1, 64]");
    }
    r->supersamples_per_axis = static_cast<int>(ss);
    Get(n, path, "background", &r->background, false);
    Get(n, path, "foreground", &r->foreground, false);
    Get(n, path, "limb_darkening", &r->limb_darkening, false);
    Get(n, path, "ambient", &r->ambient, false);
    Get(n, path, "occluder_grey", &r->occluder_grey, false);
    Get(n, path, "exposure_s", &r->exposure_s, false);
    GetVec3(n, path, "light_in_cam", &r->light_in_cam, false);
    if (!ok()) return;
    const std::string e = r->Validate();
    if (!e.empty()) Fail(n, path, e);
  }

  void OccluderNode(const YAML::Node& n, const std::string& path, Occluder* o) {
    if (!CheckKeys(n, path, {"shape", "center_mm", "radius_mm", "half_extents_mm", "rotation_deg"}))
      return;
    std::string shape;
    Get(n, path, "shape", &shape, true);
    if (!ok()) return;
    GetVec3(n, path, "center_mm", &o->center_in_world, true);
    if (shape == "sphere") {
      o->shape = Occluder::Shape::kSphere;
      Get(n, path, "radius_mm", &o->radius_mm, true);
      if (ok() && !(o->radius_mm > 0)) Fail(n["radius_mm"], Join(path, "radius_mm"), "must be > 0");
    } else if (shape == "box") {
      o->shape = Occluder::Shape::kBox;
      GetVec3(n, path, "half_extents_mm", &o->half_extents_mm, true);
      if (ok() && !(o->half_extents_mm.minCoeff() > 0)) {
        Fail(n["half_extents_mm"], Join(path, "half_extents_mm"), "must be > 0");
      }
      RotationDeg(n, path, "rotation_deg", &o->world_from_box);
    } else {
      Fail(n["shape"], Join(path, "shape"), "unknown shape '" + shape + "' (sphere, box)");
    }
  }

  void Board(const YAML::Node& n, const std::string& path, Scenario* s) {
    if (!CheckKeys(n, path, {"squares_x", "squares_y", "square_mm", "margin_mm", "mark", "poses"}))
      return;
    int64_t sx = s->board.squares_x, sy = s->board.squares_y;
    Get(n, path, "squares_x", &sx, false);
    Get(n, path, "squares_y", &sy, false);
    if (ok() && (sx < 2 || sy < 2 || sx > 100 || sy > 100)) {
      return Fail(n, path, "squares_x and squares_y must be in [2, 100]");
    }
    s->board.squares_x = static_cast<int>(sx);
    s->board.squares_y = static_cast<int>(sy);
    Get(n, path, "square_mm", &s->board.square_mm, false);
    Get(n, path, "margin_mm", &s->board.margin_mm, false);
    if (Has(n, "mark")) {
      try {
        s->board.has_mark = n["mark"].as<bool>();
      } catch (const YAML::Exception&) {
        return Fail(n["mark"], Join(path, "mark"), "expected true or false");
      }
    }
    if (!ok()) return;
    if (!Has(n, "poses")) return Fail(n, Join(path, "poses"), "missing key");
    const YAML::Node poses = n["poses"];
    if (!poses.IsSequence() || poses.size() == 0)
      return Fail(poses, Join(path, "poses"), "expected a list");
    for (size_t i = 0; i < poses.size() && ok(); ++i) {
      const std::string pp = Join(path, "poses") + "[" + std::to_string(i) + "]";
      if (!CheckKeys(poses[i], pp, {"rotation_deg", "translation_mm"})) return;
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      RotationDeg(poses[i], pp, "rotation_deg", &q);
      GetVec3(poses[i], pp, "translation_mm", &t, true);
      s->board_poses.push_back(Rigid3d(q, t));
    }
  }

  void Top(const YAML::Node& root, Scenario* s) {
    if (!CheckKeys(root, "",
                   {"base", "name", "rig", "fps", "duration_s", "start_time_s", "render", "bodies",
                    "occluders", "replay", "board", "detections"})) {
      return;
    }
    // `base: builtin:NAME` starts from a built-in: scalars and render keys given here
    // override it, lists given here (bodies, occluders, board poses) replace its lists.
    bool has_base = false;
    if (Has(root, "base")) {
      std::string base;
      Get(root, "", "base", &base, true);
      if (!ok()) return;
      if (!StartsWith(base, "builtin:")) return Fail(root["base"], "base", "must be builtin:NAME");
      Result<Scenario> b = BuiltinScenario(base.substr(8));
      if (!b.ok()) return Fail(root["base"], "base", b.status().message());
      const std::string name = s->name;
      *s = std::move(b).value();
      s->name = name;
      has_base = true;
    }
    Get(root, "", "name", &s->name, false);
    std::string rig = has_base ? "" : "builtin:paper";
    Get(root, "", "rig", &rig, false);
    if (!ok()) return;
    if (rig.empty()) {
      // keep the base's rig
    } else if (rig == "builtin:paper") {
      s->rig = PaperRig();
    } else if (StartsWith(rig, "builtin:")) {
      return Fail(root["rig"], "rig", "unknown built-in rig '" + rig + "' (builtin:paper)");
    } else {
      Result<Rig> r = ReadRig(Resolve(rig));
      if (!r.ok()) return Fail(root["rig"], "rig", r.status().message());
      s->rig = std::move(r).value();
    }
    if (Has(root, "bodies")) s->bodies.clear();
    if (Has(root, "occluders")) s->occluders.clear();
    if (Has(root, "board")) s->board_poses.clear();
    Get(root, "", "fps", &s->fps, false);
    if (ok() && !(s->fps > 0)) return Fail(root["fps"], "fps", "must be > 0");
    Get(root, "", "start_time_s", &s->start_time_s, false);
    if (Has(root, "render")) Render(root["render"], "render", &s->render);
    if (Has(root, "detections")) {
      const YAML::Node d = root["detections"];
      if (!CheckKeys(d, "detections", {"noise_px"})) return;
      Get(d, "detections", "noise_px", &s->detection_noise_px, true);
      if (ok() && !(s->detection_noise_px >= 0))
        return Fail(d["noise_px"], "detections.noise_px", "must be >= 0");
    }
    int64_t next_marker = 0;
    if (Has(root, "bodies")) {
      const YAML::Node b = root["bodies"];
      if (!b.IsSequence()) return Fail(b, "bodies", "expected a list");
      for (size_t i = 0; i < b.size() && ok(); ++i) {
        SphereBody body;
        Body(b[i], "bodies[" + std::to_string(i) + "]", &next_marker, &body);
        s->bodies.push_back(body);
      }
    }
    if (Has(root, "occluders")) {
      const YAML::Node o = root["occluders"];
      if (!o.IsSequence()) return Fail(o, "occluders", "expected a list");
      for (size_t i = 0; i < o.size() && ok(); ++i) {
        Occluder occ;
        OccluderNode(o[i], "occluders[" + std::to_string(i) + "]", &occ);
        s->occluders.push_back(occ);
      }
    }
    if (Has(root, "replay")) {
      const YAML::Node r = root["replay"];
      if (!CheckKeys(r, "replay", {"csv", "radius_mm"})) return;
      std::string csv;
      Get(r, "replay", "csv", &csv, true);
      Get(r, "replay", "radius_mm", &s->replay_radius_mm, false);
      if (!ok()) return;
      Result<RecordedMotion> m = RecordedMotion::Load(Resolve(csv));
      if (!m.ok()) return Fail(r["csv"], "replay.csv", m.status().message());
      s->replay = std::move(m).value();
    }
    if (Has(root, "board")) Board(root["board"], "board", s);
    if (!ok()) return;
    // Duration: as given, else the base's (unless its motion was replaced), else the
    // longest bounded motion, the replay's span, or 10 s.
    if (!has_base || Has(root, "bodies") || Has(root, "replay")) {
      double natural = 0;
      for (const SphereBody& b : s->bodies) natural = std::max(natural, b.trajectory.Duration());
      if (s->replay) {
        if (!Has(root, "start_time_s")) s->start_time_s = s->replay->start_time_s();
        natural = std::max(natural, s->replay->end_time_s() - s->start_time_s);
      }
      s->duration_s = natural > 0 ? natural : 10.0;
    }
    Get(root, "", "duration_s", &s->duration_s, false);
    if (ok() && !(s->duration_s >= 0))
      return Fail(root["duration_s"], "duration_s", "must be >= 0");
    if (ok() && s->bodies.empty() && !s->replay && s->board_poses.empty()) {
      Fail(root, "", "nothing to simulate: give 'bodies', 'replay' or 'board'");
    }
    if (!ok()) return;
    const std::string e = s->Validate();
    if (!e.empty()) Fail(root, "", e);
  }

 private:
  std::string base_dir_;
};

}  // namespace

Result<Scenario> ParseScenarioYaml(const std::string& text, const std::string& name,
                                   const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::ostringstream os;
    os << name << ":" << e.mark.line + 1 << ": not valid YAML: " << e.msg;
    return Status::InvalidArgument(os.str());
  }
  if (!root.IsMap()) return Status::InvalidArgument(name + ": expected a YAML mapping at the top");
  Scenario s;
  s.name = name;
  Parser parser(name, base_dir);
  try {
    parser.Top(root, &s);
  } catch (const YAML::Exception& e) {
    // Anything yaml-cpp still throws (an odd node type) becomes an error, not a crash.
    std::ostringstream os;
    os << name << ":" << e.mark.line + 1 << ": " << e.msg;
    return Status::InvalidArgument(os.str());
  }
  if (!parser.ok()) return Status::InvalidArgument(parser.error());
  return s;
}

Result<Scenario> LoadScenario(const std::string& spec) {
  if (StartsWith(spec, "builtin:")) return BuiltinScenario(spec.substr(8));
  std::string text;
  if (!ReadTextFile(spec, &text)) {
    return Status::NotFound(
        spec + ": cannot read the scenario file (or use builtin:NAME; see `ocelli sim --list`)");
  }
  return ParseScenarioYaml(text, spec, std::filesystem::path(spec).parent_path().string());
}

}  // namespace ocelli
