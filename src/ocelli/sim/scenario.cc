#include "ocelli/sim/scenario.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>

#include "ocelli/camera/sphere_image.h"
#include "ocelli/io/csv_tables.h"
#include "ocelli/io/frame_folder.h"
#include "ocelli/util/check.h"
#include "ocelli/util/limits.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

Eigen::Quaterniond BodyRotation(const SphereBody& body, double t) {
  Eigen::Quaterniond r = body.world_from_body0;
  if (body.wobble_amplitude_rad != 0) {
    r = r * Eigen::Quaterniond(
                Eigen::AngleAxisd(body.wobble_amplitude_rad * std::sin(body.wobble_rad_per_s * t),
                                  body.wobble_axis_in_body.normalized()));
  }
  if (body.spin_rad_per_s == 0) return r;
  return Eigen::Quaterniond(
             Eigen::AngleAxisd(body.spin_rad_per_s * t, body.spin_axis.normalized())) *
         r;
}

Eigen::Vector3d SphereCenter(const SphereBody& body, int i, double t) {
  return body.WorldFromBodyAt(t) * body.offsets_mm[i];
}

// Central differences: exact enough for motion blur and independent of the motion type.
constexpr double kVelocityStep_s = 1e-4;

std::string Fmt(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, v);
  return buf;
}

}  // namespace

int SphereBody::HiddenMarkerAt(double t) const {
  if (!(hide_one_marker_period_s > 0) || offsets_mm.empty()) return -1;
  const int slots = static_cast<int>(offsets_mm.size()) + 1;
  const int64_t k = static_cast<int64_t>(std::floor(t / hide_one_marker_period_s));
  const int slot = static_cast<int>(((k % slots) + slots) % slots);
  return slot < slots - 1 ? slot : -1;
}

Rigid3d SphereBody::WorldFromBodyAt(double t) const {
  const double tb = t + time_offset_s;
  const Eigen::Quaterniond r = BodyRotation(*this, tb);
  return Rigid3d(r, trajectory.PositionAt(tb) - r * trajectory_point_in_body_mm);
}

uint64_t FrameCameraSeed(uint64_t seed, int64_t frame, CameraId camera) {
  uint64_t h = SplitMix64(seed);
  h = SplitMix64(h ^ static_cast<uint64_t>(frame));
  h = SplitMix64(h ^ static_cast<uint64_t>(camera.value));
  return h;
}

int Scenario::NumFrames() const {
  if (IsBoard()) return static_cast<int>(board_poses.size());
  return static_cast<int>(std::floor(duration_s * fps + 1e-9)) + 1;
}

SimFrame Scenario::Frame(int k) const {
  SimFrame frame;
  frame.index = k;
  frame.time_s = FrameTime(k);
  if (IsBoard()) return frame;
  const double t = frame.time_s, h = kVelocityStep_s;
  for (const SphereBody& body : bodies) {
    if (!body.PresentAt(t)) continue;
    const int hidden = body.HiddenMarkerAt(t);
    for (size_t i = 0; i < body.offsets_mm.size(); ++i) {
      if (static_cast<int>(i) == hidden) continue;
      SphereInstance s;
      s.marker = body.markers[i];
      s.radius_mm = body.radius_mm;
      s.center_in_world = SphereCenter(body, static_cast<int>(i), t);
      s.velocity_mm_per_s = (SphereCenter(body, static_cast<int>(i), t + h) -
                             SphereCenter(body, static_cast<int>(i), t - h)) /
                            (2 * h);
      frame.spheres.push_back(s);
    }
  }
  if (replay) {
    for (MarkerId m : replay->Markers()) {
      SphereInstance s;
      s.marker = m;
      s.radius_mm = replay_radius_mm;
      if (!replay->PositionAt(m, t, &s.center_in_world)) continue;
      Eigen::Vector3d a, b;
      if (replay->PositionAt(m, t - h, &a) && replay->PositionAt(m, t + h, &b)) {
        s.velocity_mm_per_s = (b - a) / (2 * h);
      }
      frame.spheres.push_back(s);
    }
  }
  return frame;
}

cv::Mat Scenario::RenderCamera(int k, int camera_index, uint64_t seed) const {
  OCELLI_CHECK(camera_index >= 0 && camera_index < static_cast<int>(rig.cameras.size()));
  const Camera& cam = rig.cameras[camera_index];
  std::mt19937_64 rng(FrameCameraSeed(seed, k, cam.camera_id));
  if (IsBoard()) {
    OCELLI_CHECK(k >= 0 && k < static_cast<int>(board_poses.size()));
    return RenderBoard(cam, board, board_poses[k], render, &rng);
  }
  return RenderScene(cam, Frame(k).spheres, occluders, render, &rng);
}

std::vector<cv::Mat> Scenario::RenderFrame(int k, uint64_t seed) const {
  std::vector<cv::Mat> out;
  const SimFrame frame = Frame(k);
  for (const Camera& cam : rig.cameras) {
    std::mt19937_64 rng(FrameCameraSeed(seed, k, cam.camera_id));
    if (IsBoard()) {
      OCELLI_CHECK(k >= 0 && k < static_cast<int>(board_poses.size()));
      out.push_back(RenderBoard(cam, board, board_poses[k], render, &rng));
    } else {
      out.push_back(RenderScene(cam, frame.spheres, occluders, render, &rng));
    }
  }
  return out;
}

std::vector<Detection> Scenario::SimulateDetections(int k, int camera_index, uint64_t seed) const {
  OCELLI_CHECK(camera_index >= 0 && camera_index < static_cast<int>(rig.cameras.size()));
  const Camera& cam = rig.cameras[camera_index];
  // Another stream than the image noise of the same (seed, frame, camera).
  std::mt19937_64 rng(SplitMix64(FrameCameraSeed(seed, k, cam.camera_id) ^ 0xde7ec7));
  std::normal_distribution<double> noise(0.0, detection_noise_px);
  const SimFrame frame = Frame(k);
  struct Disc {
    Eigen::Vector2d uv;
    double radius;
    bool merged;
  };
  std::vector<Disc> discs;
  for (size_t i = 0; i < frame.spheres.size(); ++i) {
    const SphereInstance& s = frame.spheres[i];
    const SphereVisibility v =
        ComputeSphereVisibility(cam, frame.spheres, static_cast<int>(i), occluders);
    if (!v.in_front || !v.inside_image || v.occluded_fraction > 0.5) continue;
    const std::optional<Eigen::Vector2d> uv = cam.ImgFromWorld(s.center_in_world);
    const std::optional<SphereSilhouette> silhouette =
        ProjectSphereSilhouette(cam, cam.cam_from_world * s.center_in_world, s.radius_mm);
    if (!uv || !silhouette) continue;
    discs.push_back({*uv, silhouette->radius_px, false});
  }
  // Discs that overlap are one blob: its area-weighted centre, flagged.
  for (size_t i = 0; i < discs.size(); ++i) {
    for (size_t j = i + 1; j < discs.size(); ++j) {
      if ((discs[i].uv - discs[j].uv).norm() >= discs[i].radius + discs[j].radius) continue;
      const double ai = discs[i].radius * discs[i].radius, aj = discs[j].radius * discs[j].radius;
      discs[i].uv = (ai * discs[i].uv + aj * discs[j].uv) / (ai + aj);
      discs[i].radius = std::sqrt(ai + aj);
      discs[i].merged = true;
      discs.erase(discs.begin() + static_cast<std::ptrdiff_t>(j));
      j = i;  // the grown disc may now reach another
    }
  }
  std::vector<Detection> out;
  for (const Disc& d : discs) {
    Detection det;
    det.uv_px = d.uv + DrawVector2(noise, rng);
    det.radius_px = d.radius;
    det.score = 1;
    det.merged = d.merged;
    out.push_back(det);
  }
  return out;
}

std::vector<SphereTruth2d> Scenario::Truth2d(int k) const {
  std::vector<SphereTruth2d> out;
  const SimFrame frame = Frame(k);
  for (const Camera& cam : rig.cameras) {
    for (size_t i = 0; i < frame.spheres.size(); ++i) {
      SphereTruth2d t;
      t.frame = k;
      t.camera = cam.camera_id;
      t.marker = frame.spheres[i].marker;
      t.uv_px = ProjectedCenter(cam, frame.spheres[i].center_in_world);
      t.visibility = ComputeSphereVisibility(cam, frame.spheres, static_cast<int>(i), occluders);
      out.push_back(t);
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> Scenario::BoardCornersInWorld(int k) const {
  OCELLI_CHECK(k >= 0 && k < static_cast<int>(board_poses.size()));
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& c : board.CornersInBoard()) out.push_back(board_poses[k] * c);
  return out;
}

std::string Scenario::Validate() const {
  std::ostringstream os;
  if (rig.cameras.empty()) return "the rig has no cameras";
  if (rig.cameras.size() > static_cast<size_t>(kMaxCameras)) {
    os << rig.cameras.size() << " cameras, at most " << kMaxCameras;
    return os.str();
  }
  std::set<CameraId> ids;
  for (const Camera& cam : rig.cameras) {
    if (!ids.insert(cam.camera_id).second) {
      os << "camera id " << cam.camera_id << " appears twice";
      return os.str();
    }
    const std::string e = cam.Validate();
    if (!e.empty()) return "camera " + std::to_string(cam.camera_id.value) + ": " + e;
  }
  if (!(fps > 0) || !std::isfinite(fps)) return "fps must be > 0";
  if (!(duration_s >= 0) || !std::isfinite(duration_s)) return "duration_s must be >= 0";
  // The frame count is an int: 1e9 s would wrap it (and be a run without end).
  if (duration_s * fps + 1 > static_cast<double>(kMaxFrames)) {
    os << "duration_s " << duration_s << " at " << fps << " fps is more than " << kMaxFrames
       << " frames";
    return os.str();
  }
  if (!std::isfinite(start_time_s)) return "start_time_s must be finite";
  if (!(detection_noise_px >= 0) || !std::isfinite(detection_noise_px))
    return "detections: noise_px must be >= 0";
  if (SimulatesDetections() && IsBoard()) return "a board scenario cannot simulate detections";
  std::string e = render.Validate();
  if (!e.empty()) return "render: " + e;
  std::set<MarkerId> markers;
  std::set<std::string> names;
  for (size_t b = 0; b < bodies.size(); ++b) {
    const SphereBody& body = bodies[b];
    const std::string where = "bodies[" + std::to_string(b) + "]: ";
    if (!body.name.empty() && !names.insert(body.name).second)
      return where + "name '" + body.name + "' used twice";
    if (!(body.hide_one_marker_period_s >= 0))
      return where + "hide_one_marker_period_s must be >= 0";
    if (std::isnan(body.present_from_s) || std::isnan(body.present_until_s) ||
        !(body.present_from_s < body.present_until_s))
      return where + "present_s: the start must come before the end";
    if (body.markers.size() != body.offsets_mm.size()) {
      return where + "markers and offsets_mm differ in length";
    }
    if (body.offsets_mm.empty()) return where + "no spheres";
    if (!(body.radius_mm > 0)) return where + "radius_mm must be > 0";
    if (!body.spin_axis.allFinite() || body.spin_axis.norm() < 1e-12)
      return where + "spin axis must be non-zero";
    for (MarkerId m : body.markers) {
      if (!markers.insert(m).second)
        return where + "marker " + std::to_string(m.value) + " used twice";
    }
    e = body.trajectory.Validate();
    if (!e.empty()) return where + "trajectory: " + e;
  }
  if (replay) {
    if (!(replay_radius_mm > 0)) return "replay: radius_mm must be > 0";
    for (MarkerId m : replay->Markers()) {
      if (markers.count(m))
        return "replay: marker " + std::to_string(m.value) + " is also on a body";
    }
  }
  if (board.squares_x < 2 || board.squares_y < 2 || !(board.square_mm > 0)) {
    return "board: needs >= 2x2 squares of positive size";
  }
  return "";
}

Status WriteSimulation(const Scenario& scenario, const std::string& out_dir, int max_frames,
                       uint64_t seed) {
  namespace fs = std::filesystem;
  const std::string err = scenario.Validate();
  if (!err.empty()) return Status::InvalidArgument(scenario.name + ": " + err);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return Status::IoError(out_dir + ": cannot create directory: " + ec.message());
  for (const Camera& cam : scenario.rig.cameras) {
    if (scenario.SimulatesDetections()) break;
    const fs::path dir = fs::path(out_dir) / CameraFolderName(cam.camera_id.value);
    fs::create_directories(dir, ec);
    if (ec) return Status::IoError(dir.string() + ": cannot create directory: " + ec.message());
  }
  Status st = WriteRig((fs::path(out_dir) / "rig.yaml").string(), scenario.rig);
  if (!st.ok()) return st;

  const std::string truth_path = (fs::path(out_dir) / "truth.csv").string();
  const std::string truth2d_path = (fs::path(out_dir) / "truth_2d.csv").string();
  std::ofstream truth(truth_path), truth2d(truth2d_path);
  if (!truth) return Status::IoError(truth_path + ": cannot write");
  if (!truth2d) return Status::IoError(truth2d_path + ": cannot write");
  truth << "frame,time_s,marker,x_mm,y_mm,z_mm\n";
  truth2d << "frame,camera,marker,u_px,v_px,visible\n";
  std::ofstream board_truth, board_truth2d;
  if (scenario.IsBoard()) {
    board_truth.open((fs::path(out_dir) / "board_truth.csv").string());
    board_truth2d.open((fs::path(out_dir) / "board_truth_2d.csv").string());
    if (!board_truth || !board_truth2d)
      return Status::IoError(out_dir + ": cannot write board_truth.csv");
    board_truth << "frame,corner,x_mm,y_mm,z_mm\n";
    board_truth2d << "frame,camera,corner,u_px,v_px,visible\n";
  }

  int n = scenario.NumFrames();
  if (max_frames >= 0) n = std::min(n, max_frames);
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, 1};
  std::vector<DetectionRow> detections;
  for (int k = 0; k < n; ++k) {
    const SimFrame frame = scenario.Frame(k);
    std::vector<cv::Mat> images;
    if (scenario.SimulatesDetections()) {
      for (size_t c = 0; c < scenario.rig.cameras.size(); ++c) {
        for (const Detection& d : scenario.SimulateDetections(k, static_cast<int>(c), seed)) {
          detections.push_back({k, scenario.rig.cameras[c].camera_id.value, d.uv_px.x(),
                                d.uv_px.y(), d.radius_px, d.score});
        }
      }
    } else {
      images = scenario.RenderFrame(k, seed);
    }
    for (size_t c = 0; c < images.size(); ++c) {
      const fs::path p = FrameImagePath(out_dir, scenario.rig.cameras[c].camera_id.value, k);
      bool ok = false;
      try {
        ok = cv::imwrite(p.string(), images[c], png);
      } catch (const cv::Exception& e) {
        return Status::IoError(p.string() + ": " + e.what());
      }
      if (!ok) return Status::IoError(p.string() + ": cannot write image");
    }
    for (const SphereInstance& s : frame.spheres) {
      truth << k << "," << Fmt("%.9f", frame.time_s) << "," << s.marker.value << ","
            << Fmt("%.6f", s.center_in_world.x()) << "," << Fmt("%.6f", s.center_in_world.y())
            << "," << Fmt("%.6f", s.center_in_world.z()) << "\n";
    }
    if (!scenario.IsBoard()) {
      for (const SphereTruth2d& t : scenario.Truth2d(k)) {
        truth2d << k << "," << t.camera.value << "," << t.marker.value << ","
                << (t.uv_px ? Fmt("%.6f", t.uv_px->x()) : "nan") << ","
                << (t.uv_px ? Fmt("%.6f", t.uv_px->y()) : "nan") << ","
                << (t.visibility.visible ? 1 : 0) << "\n";
      }
    } else {
      const std::vector<Eigen::Vector3d> corners = scenario.BoardCornersInWorld(k);
      for (size_t i = 0; i < corners.size(); ++i) {
        board_truth << k << "," << i << "," << Fmt("%.6f", corners[i].x()) << ","
                    << Fmt("%.6f", corners[i].y()) << "," << Fmt("%.6f", corners[i].z()) << "\n";
      }
      for (const Camera& cam : scenario.rig.cameras) {
        for (size_t i = 0; i < corners.size(); ++i) {
          const std::optional<Eigen::Vector2d> uv = cam.ImgFromWorld(corners[i]);
          board_truth2d << k << "," << cam.camera_id.value << "," << i << ","
                        << (uv ? Fmt("%.6f", uv->x()) : "nan") << ","
                        << (uv ? Fmt("%.6f", uv->y()) : "nan") << ","
                        << ((uv && cam.InImage(*uv)) ? 1 : 0) << "\n";
        }
      }
    }
  }
  truth.close();
  truth2d.close();
  if (!truth || !truth2d) return Status::IoError(out_dir + ": writing the truth files failed");
  if (scenario.SimulatesDetections()) {
    return WriteDetectionsCsv((fs::path(out_dir) / "detections.csv").string(), detections);
  }
  return Status::Ok();
}

}  // namespace ocelli
