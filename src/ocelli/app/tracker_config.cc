#include "ocelli/app/tracker_config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <variant>
#include <vector>

#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/frame_set_detector.h"

namespace ocelli {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A key whose value is one of a few names.
struct Choice {
  std::function<std::string()> get;
  std::function<bool(const std::string&)> set;
  const char* names;  // "a | b | c", for the comment and the error
};

using Target = std::variant<double*, int*, int64_t*, bool*, std::string*, Choice>;

// Accepted values: [min, max], min excluded when min_open.
struct Range {
  double min = -kInf;
  double max = kInf;
  bool min_open = false;
};
constexpr Range kAny{};
constexpr Range kPositive{0, kInf, true};
constexpr Range kNonNegative{0, kInf, false};
constexpr Range kAtLeastOne{1, kInf, false};
constexpr Range kFraction{0, 1, false};

struct Key {
  std::string section;  // "" (top) or "detection.blob"
  std::string name;
  Target target;
  Range range;
  std::string help;
};

// Sections in print order (a section is printed after the keys of its parent), with their
// comments.
const std::vector<std::pair<std::string, std::string>>& Sections() {
  static const std::vector<std::pair<std::string, std::string>> s = {
      {"", ""},
      {"detection", "Sphere detection in each camera's images (detect/)."},
      {"detection.blob", "The fast detector: threshold, components, sub-pixel centre."},
      {"detection.hough", "The papers' circular Hough transform."},
      {"tracking_2d", "Per-camera 2-D tracks (track/tracker2d.h) and their association."},
      {"tracking_2d.motion",
       "Constant-acceleration filter of the 2-D tracks, in pixels and seconds."},
      {"correspondence", "Which observations of which cameras are one marker (recon/)."},
      {"reconstruction", "Triangulation (DLT + LM) and outlier rejection."},
      {"tracking_3d", "3-D marker tracks: ids, coasting, re-acquisition."},
      {"tracking_3d.motion",
       "Constant-acceleration filter of the 3-D tracks, in millimetres and seconds."},
      {"bodies",
       "Rigid bodies (bodies/, docs/bodies.md): identification, pose, prediction. The "
       "designs come from `ocelli track --bodies FILE` or the main's `bodies:` key."},
  };
  return s;
}

std::vector<Key> Keys(TrackerOptions* o) {
  CameraStageOptions& cam = o->camera;
  BlobDetectorOptions& blob = cam.blob;
  HoughDetectorOptions& hough = cam.hough;
  Tracker2dOptions& t2 = cam.tracker;
  MarkerTrackerOptions& t3 = o->main.tracker;
  CorrespondenceOptions& corr = t3.correspondence;
  ReconstructorOptions& rec = t3.reconstruction;
  auto motion = [](const std::string& section, ConstantAccelerationOptions* m,
                   const std::string& unit) {
    return std::vector<Key>{
        {section, "process_jerk_std_" + unit + "_per_s2_5", &m->process_jerk_std, kPositive,
         "square root of the power spectral density of the white jerk noise"},
        {section, "measurement_std_" + unit, &m->measurement_std, kPositive,
         "standard deviation of a measured position per axis"},
        {section, "initial_velocity_std_" + unit + "_per_s", &m->initial_velocity_std, kPositive,
         "prior standard deviation of a new track's velocity"},
        {section, "initial_acceleration_std_" + unit + "_per_s2", &m->initial_acceleration_std,
         kPositive, "prior standard deviation of a new track's acceleration"},
        {section, "two_point_start", &m->two_point_start, kAny,
         "a track's second position starts its velocity (two-point differencing)"},
        {section, "inflation_sigmas", &m->inflation_sigmas, kNonNegative,
         "a measurement farther than this many standard deviations from the prediction "
         "inflates the covariance to reach it (impacts, stops; 0: off)"},
    };
  };
  std::vector<Key> k = {
      {"", "camera_threads", &o->camera_threads, kAtLeastOne,
       "threads running the camera stages of one frame set (1: in-line)"},

      {"detection", "detector",
       Choice{[&cam] { return cam.detector; },
              [&cam](const std::string& v) {
                DetectMethod m;
                if (!DetectMethodFromName(v, &m)) return false;
                cam.detector = v;
                return true;
              },
              "fast | hough"},
       kAny, "the sphere detector"},
      {"detection", "sphere_radius_mm", &cam.sphere_radius_mm, kNonNegative,
       "radius of the spheres for the perspective correction of their centres (0: none); "
       "simulated scenes use the scenario's"},
      {"detection", "noise_sigma_px", &rec.triangulation.sigma_px, kPositive,
       "standard deviation of a detected centre per coordinate: the triangulation "
       "covariance (and so the 3-D filter's measurement noise), the reprojection limit "
       "and the rays' agreement scale with it (used by the main); with estimate_noise, "
       "the least noise assumed"},
      {"detection", "estimate_noise", &t3.estimate_noise, kAny,
       "estimate the detection noise online from the reprojection residuals and use it "
       "where it exceeds noise_sigma_px (far cameras, blurred or tiny blobs)"},
      {"detection", "noise_window_points", &t3.noise_window_points, kAtLeastOne,
       "the online estimate forgets with a horizon of this many points"},
      {"detection", "min_radius_px", &cam.min_radius_px, kAtLeastOne,
       "smallest imaged sphere radius accepted"},
      {"detection", "max_radius_px", &cam.max_radius_px, kPositive,
       "largest imaged sphere radius accepted"},
      {"detection", "drop_crowded", &cam.drop_crowded, kAny,
       "a blob whose centre window (radius + blob.window_margin_px) reaches another blob "
       "is kept out of 3-D (its centre is biased by the other's light)"},

      {"detection.blob", "threshold_mode",
       Choice{
           [&blob] { return std::string(ThresholdModeName(blob.threshold_mode)); },
           [&blob](const std::string& v) { return ThresholdModeFromName(v, &blob.threshold_mode); },
           "auto | adaptive | fixed"},
       kAny,
       "auto: background + max(auto_k_sigma * noise, min_contrast) over the frame; "
       "adaptive: the same per tile; fixed: fixed_threshold_grey"},
      {"detection.blob", "fixed_threshold_grey", &blob.fixed_threshold, Range{0, 254},
       "fixed mode: pixels brighter than this grey level"},
      {"detection.blob", "auto_k_sigma", &blob.auto_k_sigma, kPositive,
       "auto/adaptive: the threshold in image noise standard deviations above the background"},
      {"detection.blob", "min_contrast_grey", &blob.min_contrast, Range{0, 254, true},
       "auto/adaptive: the threshold is at least this far above the background"},
      {"detection.blob", "sample_step_px", &blob.sample_step, kAtLeastOne,
       "auto/adaptive: background and noise from every n-th pixel of every n-th row"},
      {"detection.blob", "adaptive_tile_px", &blob.adaptive_tile_px, Range{32, kInf},
       "adaptive: tile side, a multiple of 32"},
      {"detection.blob", "scan_row_step_rows", &blob.scan_row_step, kNonNegative,
       "coarse scan reads every n-th row whole (0: from min_radius_px; 1: every row)"},
      {"detection.blob", "min_roundness", &blob.min_roundness, Range{0, 1, true},
       "minor/major axis ratio of one sphere's blob"},
      {"detection.blob", "merged_min_area_factor", &blob.merged_min_area_factor, kAtLeastOne,
       "a less round blob with at least this many discs of its minor radius is flagged "
       "merged (touching spheres)"},
      {"detection.blob", "report_clipped", &blob.report_clipped, kAny,
       "report blobs cut by the image border (flagged) instead of dropping them"},
      {"detection.blob", "report_merged", &blob.report_merged, kAny,
       "report merged blobs (flagged) instead of dropping them"},
      {"detection.blob", "center_method",
       Choice{
           [&blob] { return std::string(BlobCenterMethodName(blob.center_method)); },
           [&blob](const std::string& v) {
             return BlobCenterMethodFromName(v, &blob.center_method);
           },
           "auto (per blob: centroid for even discs, ellipse for lit balls) | centroid | ellipse"},
       kAny,
       "sub-pixel centre: weighted centroid, an ellipse fitted to edge points, or chosen per "
       "blob (auto)"},
      {"detection.blob", "auto_lean_px", &blob.auto_lean_px, kNonNegative,
       "auto: a blob of radius 3 px whose weighted centroid leans this far (px) from its area "
       "centroid is fitted by its edge (the lean allowed falls as 1 / sqrt(radius))"},
      {"detection.blob", "auto_lean_fraction", &blob.auto_lean_fraction, kNonNegative,
       "auto: ... or this fraction of its radius, if larger"},
      {"detection.blob", "edge_level", &blob.edge_level, Range{0.01, 0.99},
       "edge fits: the edge is where the grey crosses this fraction of the rim's contrast"},
      {"detection.blob", "edge_passes", &blob.edge_passes, Range{1, 5},
       "edge fits: passes of rays, each from the previous pass's ellipse"},
      {"detection.blob", "shading_fit_iterations", &blob.shading_fit_iterations, Range{0, 20},
       "auto: Gauss-Newton passes of the shaded-sphere fit after the edge fit (0: edge fit only)"},
      {"detection.blob", "window_margin_px", &blob.window_margin_px, kAtLeastOne,
       "the centroid window reaches this far past the blob's radius"},
      {"detection.blob", "saturation_fraction", &blob.saturation_fraction, kFraction,
       "> 0: centroid weights clamped at this fraction of the blob's core contrast"},
      {"detection.blob", "centroid_iterations", &blob.centroid_iterations, kAtLeastOne,
       "passes of the centroid, each re-centring its window"},
      {"detection.blob", "max_runs", &blob.max_runs, kAtLeastOne,
       "a frame with more bright runs than this is given up (a light into the lens)"},
      {"detection.blob", "max_detections", &blob.max_detections, kAtLeastOne,
       "at most this many detections per image"},

      {"detection.hough", "radius_step_px", &hough.radius_step_px, Range{0, 2, true},
       "step of the votes along a gradient ray"},
      {"detection.hough", "gradient_threshold_grey_per_px", &hough.gradient_threshold, kPositive,
       "edge points: Sobel gradient magnitude above this"},
      {"detection.hough", "min_vote_fraction", &hough.min_vote_fraction, kPositive,
       "a centre needs this fraction of 2 pi min_radius_px votes"},
      {"detection.hough", "min_center_distance_px", &hough.min_center_distance_px, kPositive,
       "closer peaks are one circle"},
      {"detection.hough", "accumulator_sigma_px", &hough.accumulator_sigma_px, kNonNegative,
       "Gaussian smoothing of the accumulator"},
      {"detection.hough", "min_support_fraction", &hough.min_support_fraction, Range{0, 1, true},
       "fraction of the circumference with supporting edge points"},
      {"detection.hough", "support_band_px", &hough.support_band_px, kPositive,
       "edge points this close to the circle support it"},
      {"detection.hough", "max_detections", &hough.max_detections, kAtLeastOne,
       "at most this many detections per image"},

      {"tracking_2d", "method",
       Choice{[&t2] { return std::string(AssociationMethodName(t2.method)); },
              [&t2](const std::string& v) { return ParseAssociationMethod(v, &t2.method); },
              "exact | papers | hungarian"},
       kAny, "association of detections with tracks: optimal A*, the papers' search, Hungarian"},
      {"tracking_2d", "reward_c_px", &t2.association.C, kPositive,
       "C of the reward C / (d + C): a detection this far from its prediction earns 1/2"},
      {"tracking_2d", "gate_px", &t2.association.d_max, kPositive,
       "d_max: no detection farther than this from a track's prediction joins it"},
      {"tracking_2d", "papers_max_goals", &t2.association.max_goals, kAtLeastOne,
       "papers: the search stops after this many goals"},
      {"tracking_2d", "papers_max_nodes", &t2.association.max_nodes, kAtLeastOne,
       "papers: node budget of the search"},
      {"tracking_2d", "exact_max_nodes", &t2.association.exact_max_nodes, kAtLeastOne,
       "exact: node budget per connected component, then Hungarian"},
      {"tracking_2d", "gate_sigmas", &t2.gate_sigmas, kNonNegative,
       "a track's gate is at least this many standard deviations of its predicted "
       "measurement (chi-square: 4 holds 99.97 %)"},
      {"tracking_2d", "turn_gate_factor", &t2.turn_gate_factor, kNonNegative,
       "... and at least this many times the distance it moves per frame (2: a reversal)"},
      {"tracking_2d", "max_coast_frames", &t2.max_coast_frames, kNonNegative,
       "a track missing this many frames in a row keeps its id; one more and it ends"},
      {"tracking_2d", "skip_merged_updates", &t2.skip_merged_updates, kAny,
       "merged blobs get a track id but never correct or start a track"},

      {"correspondence", "method",
       Choice{[&corr] { return std::string(CorrespondenceMethodName(corr.method)); },
              [&corr](const std::string& v) { return ParseCorrespondenceMethod(v, &corr.method); },
              "seeded | papers"},
       kAny,
       "seeded: the papers' rules without search where there is no choice; papers: as "
       "published"},
      {"correspondence", "reward_c_mm", &corr.c_mm, kPositive,
       "C of the reward C / (d + C) of a ray d from the intersection"},
      {"correspondence", "d_max_mm", &corr.d_max_mm, kPositive,
       "distance given to a camera that does not see the marker; no farther ray joins"},
      {"correspondence", "papers_max_goals", &corr.max_goals, kAtLeastOne,
       "papers: the search stops after this many goals"},
      {"correspondence", "goal_distance_threshold_mm", &corr.goal_distance_threshold_mm, kPositive,
       "a marker's rays must pass on average this close to their intersection"},
      {"correspondence", "n_min_cameras", &corr.n_min_cameras, kAtLeastOne,
       "a known marker needs more than this many cameras"},
      {"correspondence", "n_min_cameras_new", &corr.n_min_cameras_new, kAtLeastOne,
       "a new marker needs more than this many cameras"},
      {"correspondence", "drop_estimated_outliers", &corr.drop_estimated_outliers, kAny,
       "seeded: a known marker over the threshold drops its farthest rays"},
      {"correspondence", "anchor_distance_mm", &corr.anchor_distance_mm, kNonNegative,
       "seeded: a known marker without a goal takes rays this close to its prediction"},
      {"correspondence", "adopt_distance_mm", &corr.adopt_distance_mm, kNonNegative,
       "a known marker adopts a camera's unclaimed detection this close to it"},
      {"correspondence", "min_ray_sin_angle", &corr.min_ray_sin_angle, kFraction,
       "ray pairs closer to parallel than this sine give no intersection"},
      {"correspondence", "gate_sigmas", &corr.gate_sigmas, kNonNegative,
       "the mm thresholds above widen, per ray, to this many detection.noise_sigma_px seen "
       "at the point's range (0: fixed)"},

      {"reconstruction", "refine_lm", &rec.triangulation.refine_lm, kAny,
       "refine the DLT point by Levenberg-Marquardt on the reprojection error"},
      {"reconstruction", "max_reprojection_error_px", &rec.max_reprojection_error_px, kPositive,
       "an observation farther than this from its reprojection is dropped ..."},
      {"reconstruction", "reprojection_sigmas", &rec.reprojection_sigmas, kNonNegative,
       "... or than this many detection.noise_sigma_px, when larger"},
      {"reconstruction", "min_cameras", &rec.min_cameras, Range{2, kInf},
       "fewest cameras a marker is triangulated from"},
      {"reconstruction", "lm_max_iterations", &rec.triangulation.lm.max_iterations, kAtLeastOne,
       "LM iterations at most"},
      {"reconstruction", "lm_initial_lambda", &rec.triangulation.lm.initial_lambda, kPositive,
       "LM initial damping relative to the mean diagonal of J^T J"},
      {"reconstruction", "lm_step_tolerance", &rec.triangulation.lm.step_tolerance, kPositive,
       "LM stops when the step is below this, relative to |X| + 1"},
      {"reconstruction", "lm_cost_tolerance", &rec.triangulation.lm.cost_tolerance, kPositive,
       "LM stops when the cost falls by less than this fraction"},

      {"tracking_3d", "max_coast_s", &t3.max_coast_s, kNonNegative,
       "a track not reconstructed keeps its id this long, then ends"},
      {"tracking_3d", "confirm_frames", &t3.confirm_frames, kAtLeastOne,
       "a new track is output from its n-th consecutive frame set on"},
      {"tracking_3d", "output_coasting", &t3.output_coasting, kAny,
       "output coasting tracks at their prediction (not written to tracks.csv)"},
      {"tracking_3d", "reacquire_distance_mm", &t3.reacquire_distance_mm, kNonNegative,
       "a new marker this close to an unseen track's prediction takes its id ..."},
      {"tracking_3d", "reacquire_sigmas", &t3.reacquire_sigmas, kNonNegative,
       "... or this many standard deviations of the prediction and the new point ..."},
      {"tracking_3d", "turn_gate_factor", &t3.turn_gate_factor, kNonNegative,
       "... or this many times the distance the track moves at its speed since it was seen"},
      {"tracking_3d", "max_reacquire_distance_mm", &t3.max_reacquire_distance_mm, kNonNegative,
       "... whichever is largest, at most this far"},
      {"tracking_3d", "id_map_ttl_frames", &t3.id_map_ttl_frames, kAtLeastOne,
       "a 2-D track's marker id not confirmed for this many frame sets is forgotten"},
  };
  BodyTrackerOptions& bt = o->main.body_tracker;
  const std::vector<Key> bodies = {
      {"bodies", "gate_sigmas", &bt.identify.gate_sigmas, kPositive,
       "a distance agrees with the design within this many standard deviations of the "
       "points' noise (plus twice the design's tolerance_mm)"},
      {"bodies", "default_point_sd_mm", &bt.identify.default_point_sd_mm, kPositive,
       "standard deviation of a point without a covariance"},
      {"bodies", "min_markers", &bt.identify.min_markers, Range{3, kInf, false},
       "fewest design markers a body is found with"},
      {"bodies", "max_seeds", &bt.identify.max_seeds, kAtLeastOne,
       "search without prior: seed pairs tried per body at most"},
      {"bodies", "refine_2d", &bt.refine_2d, kAny,
       "refine the Kabsch pose on the 2-D observations (reprojection error)"},
      {"bodies", "max_refine_iterations", &bt.max_refine_iterations, kNonNegative,
       "Gauss-Newton steps from the Kabsch pose"},
      {"bodies", "max_observation_error_px", &bt.max_observation_error_px, kPositive,
       "an observation farther than this from its marker's projection is not used"},
      {"bodies", "max_predict_s", &bt.max_predict_s, kNonNegative,
       "a body not found is predicted (constant velocity and turn rate) this long"},
      {"bodies", "search_interval_s", &bt.search_interval_s, kNonNegative,
       "a body lost (or not yet seen) is searched for at most this often (0: every frame set)"},
      {"bodies", "rename_markers", &bt.rename_markers, kAny,
       "a body's markers take the body's ids (1000000 + 1000 body + marker)"},
  };
  for (const Key& b : bodies) k.push_back(b);
  for (auto& m : motion("tracking_2d.motion", &t2.motion, "px")) k.push_back(m);
  for (auto& m : motion("tracking_3d.motion", &t3.motion, "mm")) k.push_back(m);
  return k;
}

std::string Number(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string ValueText(const Target& t) {
  return std::visit(
      [](const auto& p) -> std::string {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, double*>) {
          return Number(*p);
        } else if constexpr (std::is_same_v<P, int*> || std::is_same_v<P, int64_t*>) {
          return std::to_string(*p);
        } else if constexpr (std::is_same_v<P, bool*>) {
          return *p ? "true" : "false";
        } else if constexpr (std::is_same_v<P, std::string*>) {
          return *p;
        } else {
          return p.get();
        }
      },
      t);
}

std::string RangeText(const Range& r) {
  if (r.min == -kInf && r.max == kInf) return "";
  if (r.max == kInf) return std::string(r.min_open ? "> " : ">= ") + Number(r.min);
  return std::string(r.min_open ? "> " : "") + Number(r.min) + " to " + Number(r.max);
}

bool InRange(double v, const Range& r) {
  return (r.min_open ? v > r.min : v >= r.min) && v <= r.max;
}

// The mapping of `section` (e.g. "detection.blob") under `map`, made known to r; an
// undefined node if absent.
YAML::Node SectionNode(YamlReader& r, const YAML::Node& map, const std::string& path,
                       const std::string& section, std::map<std::string, YAML::Node>* cache) {
  if (section.empty()) return map;
  if (auto it = cache->find(section); it != cache->end()) return it->second;
  const size_t dot = section.rfind('.');
  const std::string parent = dot == std::string::npos ? "" : section.substr(0, dot);
  const std::string name = dot == std::string::npos ? section : section.substr(dot + 1);
  const YAML::Node up = SectionNode(r, map, path, parent, cache);
  // (Nodes are references: copied, never assigned, so an absent one stays absent.)
  const YAML::Node n = up.IsDefined() && up.IsMap()
                           ? r.Child(up, YamlReader::Join(path, parent), name)
                           : YAML::Node();
  if (n.IsDefined() && !n.IsNull() && !n.IsMap()) {
    r.Fail(n, YamlReader::Join(path, section), "expected a mapping of settings");
  }
  cache->emplace(section, n);
  return n;
}

void ReadKey(YamlReader& r, const YAML::Node& section_node, const std::string& section_path,
             const Key& key) {
  if (!r.ok() || !section_node.IsDefined() || !section_node.IsMap()) return;
  const YAML::Node n = section_node[key.name];
  const std::string at = YamlReader::Join(section_path, key.name);
  std::visit(
      [&](const auto& p) {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, Choice>) {
          std::string v;
          r.Get(section_node, section_path, key.name, &v);
          if (r.ok() && n.IsDefined() && !n.IsNull() && !p.set(v)) {
            r.Fail(n, at, "'" + v + "' is none of " + p.names);
          }
        } else {
          using T = std::remove_pointer_t<P>;
          T v = *p;
          r.Get(section_node, section_path, key.name, &v);
          if (!r.ok()) return;
          if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
            if (!InRange(static_cast<double>(v), key.range)) {
              return r.Fail(n, at, "must be " + RangeText(key.range) + ", got " + n.Scalar());
            }
          }
          *p = v;
        }
      },
      key.target);
}

}  // namespace

void ReadTrackerOptions(YamlReader& r, const YAML::Node& map, const std::string& path,
                        TrackerOptions* options) {
  if (!r.ok()) return;
  const std::string key =
      !path.empty() && path.back() == '.' ? path.substr(0, path.size() - 1) : path;
  if (map.IsScalar()) {
    // A relative path is relative to the file that names it.
    std::filesystem::path file(map.Scalar());
    if (file.is_relative()) file = std::filesystem::path(r.file()).parent_path() / file;
    if (Status s = ReadTrackerConfigFile(file.lexically_normal().string(), options); !s.ok()) {
      r.Fail(map, key, s.message());
    }
    return;
  }
  if (!map.IsMap()) {
    return r.Fail(map, key, "expected a mapping of tracker settings or a path to a file");
  }
  TrackerOptions o = *options;
  std::map<std::string, YAML::Node> sections;
  for (const Key& key : Keys(&o)) {
    const YAML::Node s = SectionNode(r, map, path, key.section, &sections);
    ReadKey(r, s, YamlReader::Join(path, key.section), key);
  }
  for (const auto& [name, n] : sections) {
    if (n.IsDefined()) r.CheckUnknown(n, YamlReader::Join(path, name));
  }
  r.CheckUnknown(map, path);
  if (!r.ok()) return;
  if (std::string e = o.Validate(); !e.empty()) {
    return r.Fail(map, key, e);
  }
  *options = o;
}

Status ReadTrackerConfigFile(const std::string& file, TrackerOptions* options) {
  Result<YAML::Node> root = LoadYamlFile(file);
  if (!root.ok()) return root.status();
  YamlReader r(file);
  ReadTrackerOptions(r, *root, "", options);
  if (!r.ok()) return Status::InvalidArgument(r.error());
  return Status::Ok();
}

Status ReadTrackerYaml(const std::string& text, const std::string& name, TrackerOptions* options) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument(name + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (root.IsNull()) return Status::Ok();  // nothing given: nothing changes
  if (!root.IsMap()) return Status::InvalidArgument(name + ": expected a mapping of settings");
  YamlReader r(name);
  TrackerOptions next = *options;
  ReadTrackerOptions(r, root, "", &next);
  if (!r.ok()) return Status::InvalidArgument(r.error());
  *options = next;
  return Status::Ok();
}

std::string CompactTrackerConfigYaml(const TrackerOptions& options) {
  std::istringstream in(TrackerConfigYaml(options));
  std::string out, line;
  while (std::getline(in, line)) {
    const size_t first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    out += line + "\n";
  }
  return out;
}

std::string TrackerConfigYaml(const TrackerOptions& options) {
  TrackerOptions o = options;
  const std::vector<Key> keys = Keys(&o);
  std::ostringstream os;
  os << "# ocelli tracker settings (docs/tracker-config.md). Units are in the key names;\n"
        "# a key left out keeps its built-in value.\n";
  for (const auto& [section, help] : Sections()) {
    const int depth =
        section.empty() ? 0 : 1 + static_cast<int>(std::count(section.begin(), section.end(), '.'));
    const std::string indent(2 * depth, ' ');
    if (!section.empty()) {
      const std::string name = section.substr(section.rfind('.') + 1);
      const std::string up(2 * (depth - 1), ' ');
      os << "\n" << up << "# " << help << "\n" << up << name << ":\n";
    }
    for (const Key& k : keys) {
      if (k.section != section) continue;
      std::string note = k.help;
      if (const auto* c = std::get_if<Choice>(&k.target))
        note += std::string(" (") + c->names + ")";
      if (std::string range = RangeText(k.range); !range.empty()) note += " [" + range + "]";
      os << indent << "# " << note << "\n"
         << indent << k.name << ": " << ValueText(k.target) << "\n";
    }
  }
  return os.str();
}

}  // namespace ocelli
