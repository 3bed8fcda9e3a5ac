// `ocelli probe pivot|touch|fit`: the stylus as a coordinate measuring machine
// (probe/, docs/probe.md). The stylus poses come from a recording's bodies.csv or from a
// source run through the tracker with its bodies (a simulated stylus scenario is scored
// against its truth):
//
//   ocelli probe pivot (--bodies-csv FILE | --source SRC) [--body NAME] --out tip.yaml
//   ocelli probe touch (--bodies-csv FILE | --source SRC) --tip tip.yaml --out touches.csv
//   ocelli probe fit --points touches.csv --feature sphere [--feature plane:0-4 ...]
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "ocelli/app/run_tracking.h"
#include "ocelli/exe/command.h"
#include "ocelli/probe/feature_fits.h"
#include "ocelli/probe/pivot_calibration.h"
#include "ocelli/probe/touch_points.h"
#include "ocelli/sim/stylus_scenarios.h"
#include "ocelli/stream/stream_client.h"

namespace ocelli {
namespace {

struct PoseFlags {
  std::string bodies_csv, source, bodies = "scenario", body;
  double max_rmse_mm = kDefaultMaxPoseRmseMm;
  std::string from;  // a running main's live stream (protobuf, plaintext)
  double from_s = 10;
  int64_t frames = -1;
  uint64_t seed = 1;
};

struct ProbeFlags {
  PoseFlags in;
  std::string out, tip;
  double tip_radius_mm = -1;
  bool json = false;
  PivotCalibrationOptions pivot;
  DwellOptions dwell;
  std::vector<double> at_times;
  std::vector<int64_t> at_frames;
  double command_window_s = 0.2;
  std::string points, side = "auto", plane_side;
  std::vector<std::string> features;
};

void AddPoseFlags(CLI::App* c, PoseFlags* f) {
  c->add_option("--bodies-csv", f->bodies_csv, "bodies.csv of a recording (ocelli track --bodies)");
  c->add_option("--source", f->source,
                "or a source run through the tracker with bodies: sim:builtin:stylus-pivot, "
                "dir:DIR, ... (as ocelli track)");
  c->add_option("--bodies", f->bodies, "with --source: bodies.yaml, or scenario")
      ->capture_default_str();
  c->add_option("--frames", f->frames, "with --source: at most this many frames");
  c->add_option("--seed", f->seed, "with a sim source: the noise seed")->capture_default_str();
  c->add_option("--from", f->from,
                "or a running main's live stream: tcp://HOST:PORT (protobuf, plaintext; "
                "docs/stream.md), listened to for --listen-s");
  c->add_option("--listen-s", f->from_s,
                "with --from: seconds to listen, from the first frame set (waited for up to 30 s)")
      ->check(FiniteIn(0, 86400, true))
      ->capture_default_str();
  c->add_option("--body", f->body, "the stylus body's name (default: the only body)");
  c->add_option("--max-rmse-mm", f->max_rmse_mm,
                "leave out poses whose markers fit the design worse than this, mm")
      ->check(FiniteIn(0, 1e3, true))
      ->capture_default_str();
}

struct Poses {
  std::vector<StylusPose> poses;
  std::string body;
  std::optional<StylusTruth> truth;  // a simulated stylus scenario's
};

// Exit code on failure (message printed), else the poses.
Result<Poses> LoadPoses(const PoseFlags& f) {
  if (!f.bodies_csv.empty() + !f.source.empty() + !f.from.empty() != 1)
    return Status::InvalidArgument(
        "give one of --bodies-csv FILE, --source SRC or --from tcp://...");
  std::vector<BodyRow> rows;
  Poses out;
  if (!f.from.empty()) {
    StreamClientOptions so;
    so.endpoint = f.from;
    Result<std::unique_ptr<StreamClient>> client = StreamClient::Connect(so);
    if (!client.ok()) return client.status();
    // --listen-s counts from the first frame set (a main still starting is waited for, up
    // to kFirstFrameWaitS).
    constexpr double kFirstFrameWaitS = 30;
    using Clock = std::chrono::steady_clock;
    auto end = Clock::now() + std::chrono::duration<double>(kFirstFrameWaitS);
    int frames = 0;
    while (Clock::now() < end) {
      Result<std::optional<StreamFrameData>> r = (*client)->Receive(100);
      if (!r.ok()) return r.status();
      if (!r->has_value()) continue;
      if (frames++ == 0) {
        end = Clock::now() +
              std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(f.from_s));
      }
      std::vector<BodyRow> part;
      for (const BodyPose& b : (*r)->tracked.bodies) {
        BodyRow row;
        row.frame = (*r)->frame;
        row.time_s = (*r)->time_s;
        row.body = b.name;
        row.p_mm = b.world_from_body_translation;
        const Eigen::Quaterniond q = b.world_from_body_rotation.normalized();
        row.q_wxyz = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
        row.rmse_mm = b.rmse_mm;
        row.n_markers = b.predicted ? 0 : b.n_markers;
        rows.push_back(row);
      }
    }
    if (frames == 0) {
      return Status::Unavailable("no frame set from " + f.from + " in " + std::to_string(f.from_s) +
                                 " s (is the main streaming there?)");
    }
  } else if (!f.bodies_csv.empty()) {
    Result<std::vector<BodyRow>> r = ReadBodiesCsv(f.bodies_csv);
    if (!r.ok()) return r.status();
    rows = std::move(*r);
  } else {
    TrackRunOptions o;
    o.source = f.source;
    o.max_frames = f.frames;
    o.seed = f.seed;
    o.bodies = f.bodies;
    Result<TrackRunResult> run = RunTracking(o);
    if (!run.ok()) return run.status();
    rows = std::move(run->bodies);
    const std::string prefix = "sim:builtin:";
    if (f.source.rfind(prefix, 0) == 0) {
      Result<StylusScenario> s = BuildStylusScenario(f.source.substr(prefix.size()));
      if (s.ok()) out.truth = s->truth;
    }
  }
  out.body = f.body;
  if (out.body.empty()) {
    std::set<std::string> names;
    for (const BodyRow& r : rows) names.insert(r.body);
    if (names.size() != 1) {
      return Status::InvalidArgument(
          std::string(names.empty() ? "no body poses" : "several bodies") +
          " in the input; name the stylus with --body");
    }
    out.body = *names.begin();
  }
  Result<std::vector<StylusPose>> p = StylusPosesFromRows(rows, out.body, f.max_rmse_mm);
  if (!p.ok()) return p.status();
  out.poses = std::move(*p);
  return out;
}

int Fail(const char* what, const Status& s) {
  std::cerr << "ocelli probe " << what << ": " << s.message() << "\n";
  return s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kNotFound
             ? kExitBadInput
             : kExitFailure;
}

nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

int RunPivot(const ProbeFlags& f) {
  Result<Poses> in = LoadPoses(f.in);
  if (!in.ok()) return Fail("pivot", in.status());
  Result<PivotCalibration> c = CalibratePivot(in->poses, f.pivot);
  if (!c.ok()) return Fail("pivot", c.status());
  StylusTip tip;
  tip.body = in->body;
  tip.tip_in_body_mm = c->tip_in_body_mm;
  tip.tip_radius_mm = f.tip_radius_mm >= 0 ? f.tip_radius_mm
                      : in->truth          ? in->truth->tip_radius_mm
                                           : 0;
  tip.pivot_in_world_mm = c->pivot_in_world_mm;
  tip.residual_rms_mm = c->residual_rms_mm;
  tip.residual_max_mm = c->residual_max_mm;
  tip.poses = c->poses;
  if (Status s = WriteStylusTipYaml(f.out, tip); !s.ok()) return Fail("pivot", s);
  nlohmann::json j = {{"out", f.out},
                      {"body", tip.body},
                      {"poses", c->poses},
                      {"tip_in_body_mm", Vec(c->tip_in_body_mm)},
                      {"pivot_in_world_mm", Vec(c->pivot_in_world_mm)},
                      {"residual_rms_mm", c->residual_rms_mm},
                      {"residual_max_mm", c->residual_max_mm},
                      {"tip_sd_mm", c->tip_sd_mm},
                      {"rotation_spread_deg", c->rotation_spread_deg},
                      {"tip_radius_mm", tip.tip_radius_mm}};
  if (in->truth) {
    j["tip_error_mm"] = (c->tip_in_body_mm - in->truth->tip_in_body_mm).norm();
    if (in->truth->artefact.empty())
      j["pivot_error_mm"] = (c->pivot_in_world_mm - in->truth->pivot_in_world_mm).norm();
  }
  if (f.json) {
    std::cout << j.dump() << "\n";
  } else {
    std::printf(
        "wrote %s: tip (%.3f, %.3f, %.3f) mm in the body frame from %d poses, residual "
        "RMS %.3f mm, max %.3f mm, rotation spread %.1f deg",
        f.out.c_str(), c->tip_in_body_mm.x(), c->tip_in_body_mm.y(), c->tip_in_body_mm.z(),
        c->poses, c->residual_rms_mm, c->residual_max_mm, c->rotation_spread_deg);
    if (j.contains("tip_error_mm"))
      std::printf("; %.3f mm from the true tip", j["tip_error_mm"].get<double>());
    std::printf("\n");
  }
  return kExitOk;
}

int RunTouch(const ProbeFlags& f) {
  Result<StylusTip> tip = ReadStylusTipYaml(f.tip);
  if (!tip.ok()) return Fail("touch", tip.status());
  PoseFlags pf = f.in;
  if (pf.body.empty()) pf.body = tip->body;
  Result<Poses> in = LoadPoses(pf);
  if (!in.ok()) return Fail("touch", in.status());
  if (!f.at_times.empty() && !f.at_frames.empty())
    return Fail("touch", Status::InvalidArgument("give --at-times or --at-frames, not both"));
  Result<std::vector<TouchPoint>> t =
      !f.at_times.empty()    ? TouchPointsAtTimes(in->poses, *tip, f.at_times, f.command_window_s)
      : !f.at_frames.empty() ? TouchPointsAtFrames(in->poses, *tip, f.at_frames, f.command_window_s)
                             : TouchPointsFromDwells(in->poses, *tip, f.dwell);
  if (!t.ok()) return Fail("touch", t.status());
  if (t->empty()) {
    std::cerr << "ocelli probe touch: no touch in " << in->poses.size()
              << " poses (no dwell slower than " << f.dwell.dwell_speed_mm_per_s << " mm/s for "
              << f.dwell.dwell_s << " s; see --dwell-speed-mm-s, --dwell-s)\n";
    return kExitFailure;
  }
  if (Status s = WriteTouchesCsv(f.out, *t); !s.ok()) return Fail("touch", s);
  nlohmann::json j = {{"out", f.out}, {"poses", in->poses.size()}, {"touches", t->size()}};
  double sd = 0;
  for (const TouchPoint& p : *t) sd = std::max(sd, p.sd_mm);
  j["touch_sd_max_mm"] = sd;
  if (in->truth && !in->truth->touch_tips_mm.empty()) {
    // Each touch against the true tip of the dwell it lies in.
    double ss = 0, mx = 0;
    int matched = 0;
    for (const TouchPoint& p : *t) {
      for (size_t k = 0; k < in->truth->dwells_s.size(); ++k) {
        const auto [a, b] = in->truth->dwells_s[k];
        if (p.time_s < a || p.time_s > b) continue;
        const double e = (p.tip_mm - in->truth->touch_tips_mm[k]).norm();
        ss += e * e;
        mx = std::max(mx, e);
        ++matched;
      }
    }
    j["true_touches"] = in->truth->touch_tips_mm.size();
    j["matched_touches"] = matched;
    if (matched > 0) {
      j["touch_error_rms_mm"] = std::sqrt(ss / matched);
      j["touch_error_max_mm"] = mx;
    }
  }
  if (f.json) {
    std::cout << j.dump() << "\n";
  } else {
    std::printf("wrote %s: %zu touches from %zu poses (largest spread in a touch %.3f mm)",
                f.out.c_str(), t->size(), in->poses.size(), sd);
    if (j.contains("touch_error_rms_mm"))
      std::printf("; %d of %zu true touches found, error RMS %.3f mm, max %.3f mm",
                  j["matched_touches"].get<int>(), in->truth->touch_tips_mm.size(),
                  j["touch_error_rms_mm"].get<double>(), j["touch_error_max_mm"].get<double>());
    std::printf("\n");
  }
  return kExitOk;
}

// "KIND" or "KIND:FIRST-LAST" (touch indices, inclusive).
Status ParseFeatureSpec(const std::string& spec, size_t n, FeatureKind* kind, size_t* first,
                        size_t* last) {
  const size_t colon = spec.find(':');
  Result<FeatureKind> k = ParseFeatureKind(spec.substr(0, colon));
  if (!k.ok()) return Status::InvalidArgument("--feature " + spec + ": " + k.status().message());
  *kind = *k;
  *first = 0;
  *last = n - 1;
  if (colon == std::string::npos) return Status::Ok();
  long a = -1, b = -1;
  char tail = 0;
  if (std::sscanf(spec.c_str() + colon + 1, "%ld-%ld%c", &a, &b, &tail) != 2 || a < 0 || b < a) {
    return Status::InvalidArgument("--feature " + spec +
                                   ": expected KIND or KIND:FIRST-LAST (touch indices)");
  }
  if (static_cast<size_t>(b) >= n) {
    return Status::InvalidArgument("--feature " + spec + ": there are only " + std::to_string(n) +
                                   " points");
  }
  *first = static_cast<size_t>(a);
  *last = static_cast<size_t>(b);
  return Status::Ok();
}

nlohmann::json FeatureJson(const Feature& x) {
  nlohmann::json j = {{"feature", FeatureKindName(x.kind)},
                      {"points", x.points},
                      {"rms_mm", x.rms_mm},
                      {"max_mm", x.max_mm},
                      {"form_mm", x.form_mm},
                      {"compensation_mm", x.compensation_mm}};
  switch (x.kind) {
    case FeatureKind::kPlane:
      j["point_mm"] = Vec(x.point);
      j["normal"] = Vec(x.direction);
      break;
    case FeatureKind::kSphere:
      j["centre_mm"] = Vec(x.point);
      break;
    case FeatureKind::kCylinder:
      j["axis_point_mm"] = Vec(x.point);
      j["axis"] = Vec(x.direction);
      break;
    case FeatureKind::kCircle:
      j["centre_mm"] = Vec(x.point);
      j["normal"] = Vec(x.direction);
      break;
  }
  if (x.kind != FeatureKind::kPlane) {
    j["radius_mm"] = x.radius_mm;
    j["diameter_mm"] = 2 * x.radius_mm;
    j["centres_radius_mm"] = x.centres_radius_mm;
    j["stylus"] = x.stylus_outside ? "outside" : "inside";
  }
  return j;
}

int RunFit(const ProbeFlags& f) {
  Result<std::vector<TouchPoint>> pts = ReadTouchesCsv(f.points);
  if (!pts.ok()) return Fail("fit", pts.status());
  FeatureFitOptions o;
  o.tip_radius_mm = f.tip_radius_mm >= 0 ? f.tip_radius_mm : 0;
  if (!f.tip.empty()) {
    Result<StylusTip> tip = ReadStylusTipYaml(f.tip);
    if (!tip.ok()) return Fail("fit", tip.status());
    if (f.tip_radius_mm < 0) o.tip_radius_mm = tip->tip_radius_mm;
  }
  Result<StylusSide> side = ParseStylusSide(f.side);
  if (!side.ok()) return Fail("fit", side.status());
  o.side = *side;
  if (!f.plane_side.empty()) {
    const std::string& s = f.plane_side;
    double x = 0, y = 0, z = 0;
    char tail = 0;
    if (s.size() == 2 && (s[0] == '+' || s[0] == '-') && s[1] >= 'x' && s[1] <= 'z') {
      o.plane_stylus_side[s[1] - 'x'] = s[0] == '+' ? 1 : -1;
    } else if (std::sscanf(s.c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) == 3 &&
               Eigen::Vector3d(x, y, z).allFinite() && Eigen::Vector3d(x, y, z).norm() > 0) {
      o.plane_stylus_side = Eigen::Vector3d(x, y, z).normalized();
    } else {
      return Fail("fit", Status::InvalidArgument("--plane-side: '" + s +
                                                 "' is none of +x, -x, ..., -z, X,Y,Z"));
    }
  }
  std::vector<std::string> specs = f.features;
  if (specs.empty())
    return Fail("fit", Status::InvalidArgument("give --feature KIND[:FIRST-LAST]"));
  std::vector<Feature> fits;
  nlohmann::json out = {{"points_file", f.points}, {"tip_radius_mm", o.tip_radius_mm}};
  out["features"] = nlohmann::json::array();
  for (const std::string& spec : specs) {
    FeatureKind kind = FeatureKind::kPlane;
    size_t a = 0, b = 0;
    if (Status s = ParseFeatureSpec(spec, pts->size(), &kind, &a, &b); !s.ok())
      return Fail("fit", s);
    std::vector<Eigen::Vector3d> p, shafts;
    for (size_t i = a; i <= b; ++i) {
      p.push_back((*pts)[i].tip_mm);
      shafts.push_back((*pts)[i].shaft_dir);
    }
    Result<Feature> x = FitFeature(kind, p, shafts, o);
    if (!x.ok()) return Fail("fit", Status(x.status().code(), spec + ": " + x.status().message()));
    fits.push_back(*x);
    nlohmann::json j = FeatureJson(*x);
    j["spec"] = spec;
    out["features"].push_back(j);
  }
  out["relations"] = nlohmann::json::array();
  for (size_t i = 0; i < fits.size(); ++i)
    for (size_t k = i + 1; k < fits.size(); ++k) {
      const FeatureRelation r = RelateFeatures(fits[i], fits[k]);
      nlohmann::json j = {{"a", i}, {"b", k}, {"what", r.what}};
      if (r.distance_mm) j["distance_mm"] = *r.distance_mm;
      if (r.angle_deg) j["angle_deg"] = *r.angle_deg;
      out["relations"].push_back(j);
    }
  if (f.json) {
    std::cout << out.dump() << "\n";
    return kExitOk;
  }
  for (size_t i = 0; i < fits.size(); ++i) {
    const Feature& x = fits[i];
    std::printf("[%zu] %s of %d points: ", i, specs[i].c_str(), x.points);
    if (x.kind == FeatureKind::kPlane) {
      std::printf("point (%.4f, %.4f, %.4f) mm, normal (%.6f, %.6f, %.6f)", x.point.x(),
                  x.point.y(), x.point.z(), x.direction.x(), x.direction.y(), x.direction.z());
    } else {
      std::printf("%s (%.4f, %.4f, %.4f) mm",
                  x.kind == FeatureKind::kCylinder ? "axis point" : "centre", x.point.x(),
                  x.point.y(), x.point.z());
      if (x.kind != FeatureKind::kSphere)
        std::printf(", %s (%.6f, %.6f, %.6f)", x.kind == FeatureKind::kCylinder ? "axis" : "normal",
                    x.direction.x(), x.direction.y(), x.direction.z());
      std::printf(", radius %.4f mm (diameter %.4f; stylus %s, tip %+.3f mm)", x.radius_mm,
                  2 * x.radius_mm, x.stylus_outside ? "outside" : "inside", x.compensation_mm);
    }
    std::printf("; residual RMS %.4f mm, max %.4f mm, form %.4f mm\n", x.rms_mm, x.max_mm,
                x.form_mm);
  }
  for (const nlohmann::json& r : out["relations"]) {
    std::printf("[%zu]-[%zu] %s:", r["a"].get<size_t>(), r["b"].get<size_t>(),
                r["what"].get<std::string>().c_str());
    if (r.contains("distance_mm")) std::printf(" distance %.4f mm", r["distance_mm"].get<double>());
    if (r.contains("angle_deg")) std::printf(" angle %.4f deg", r["angle_deg"].get<double>());
    std::printf("\n");
  }
  return kExitOk;
}

std::function<int()> SetupProbe(CLI::App* app) {
  auto f = std::make_shared<ProbeFlags>();
  CLI::App* pivot = app->add_subcommand(
      "pivot", "calibrate the stylus tip from poses turned about a held tip (writes tip.yaml)");
  AddPoseFlags(pivot, &f->in);
  pivot->add_option("--out", f->out, "the tip file to write (YAML)")->required();
  pivot
      ->add_option("--tip-radius", f->tip_radius_mm,
                   "the tip ball's radius, mm, kept in the file (its maker's figure)")
      ->check(FiniteIn(0, 100));
  pivot->add_option("--min-poses", f->pivot.min_poses, "refuse fewer poses")->capture_default_str();
  pivot
      ->add_option("--min-spread-deg", f->pivot.min_rotation_spread_deg,
                   "refuse less rotation about the worst-constrained direction, deg")
      ->check(FiniteIn(0, 89))
      ->capture_default_str();
  pivot->add_option("--huber", f->pivot.huber_mm, "robust refinement scale, mm (0: linear only)")
      ->check(FiniteIn(0, 1e3))
      ->capture_default_str();
  pivot->add_flag("--json", f->json, "print one JSON object");

  CLI::App* touch = app->add_subcommand(
      "touch", "touch points where the tip dwelt (or at given times/frames): touches.csv");
  AddPoseFlags(touch, &f->in);
  touch->add_option("--tip", f->tip, "the tip file of ocelli probe pivot")->required();
  touch->add_option("--out", f->out, "touches.csv to write")->required();
  touch
      ->add_option("--dwell-speed-mm-s", f->dwell.dwell_speed_mm_per_s,
                   "a dwell: the tip slower than this, mm/s")
      ->check(FiniteIn(0, 1e4, true))
      ->capture_default_str();
  touch->add_option("--dwell-s", f->dwell.dwell_s, "for at least this long, s")
      ->check(FiniteIn(0, 1e4, true))
      ->capture_default_str();
  touch->add_option("--speed-window-s", f->dwell.speed_window_s, "the speed's time span, s")
      ->check(FiniteIn(0, 10, true))
      ->capture_default_str();
  touch->add_option("--at-times", f->at_times, "instead: touches at these times, s (t1,t2,...)")
      ->delimiter(',');
  touch->add_option("--at-frames", f->at_frames, "instead: touches at these frames")
      ->delimiter(',');
  touch
      ->add_option("--command-window-s", f->command_window_s,
                   "a commanded touch averages the poses this long before it, s")
      ->check(FiniteIn(0, 100))
      ->capture_default_str();
  touch->add_flag("--json", f->json, "print one JSON object");

  CLI::App* fit = app->add_subcommand(
      "fit", "fit planes, spheres, cylinders, circles to touched points; distances between them");
  fit->add_option("--points", f->points, "touches.csv (or any CSV naming x_mm,y_mm,z_mm or x,y,z)")
      ->required();
  fit->add_option("--feature", f->features,
                  "plane|sphere|cylinder|circle[:FIRST-LAST] (touch indices); repeat for "
                  "several, their distances and angles are printed")
      ->required();
  fit->add_option("--tip-radius", f->tip_radius_mm, "the tip ball's radius, mm (default: --tip's)")
      ->check(FiniteIn(0, 100));
  fit->add_option("--tip", f->tip, "the tip file (for its radius)");
  fit->add_option(
         "--side", f->side,
         "sphere/cylinder/circle: the stylus was outside or inside (auto: from the shafts)")
      ->capture_default_str();
  fit->add_option("--plane-side", f->plane_side,
                  "plane: where the stylus was, +x..-z or X,Y,Z (default: from the shafts)");
  fit->add_flag("--json", f->json, "print one JSON object");
  app->require_subcommand(1);
  return [=]() {
    if (pivot->parsed()) return RunPivot(*f);
    if (touch->parsed()) return RunTouch(*f);
    return RunFit(*f);
  };
}

OCELLI_REGISTER_COMMAND("probe", "the stylus touch probe: pivot calibration, touches, fits",
                        SetupProbe);

}  // namespace
}  // namespace ocelli
