#include "ocelli/calib/rig_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <set>

#include "ocelli/calib/reprojection_cost.h"
#include "ocelli/calib/zhang.h"
#include "ocelli/util/check.h"

namespace ocelli {

std::string RigCalibrationOptions::Validate() const {
  if (model != CameraModelId::kOpenCV && model != CameraModelId::kZhang &&
      model != CameraModelId::kZhangInverse) {
    return "model must be opencv, zhang or zhang_inverse";
  }
  if (board.inner_cols() < 2 || board.inner_rows() < 2) return "the board needs >= 3x3 squares";
  if (min_views_per_camera < 3) return "min_views_per_camera must be >= 3";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

namespace {

struct PoseParams {
  std::array<double, 3> aa{};
  std::array<double, 3> t{};
  static PoseParams From(const Rigid3d& r) {
    PoseParams p;
    const Eigen::Matrix3d R = r.RotationMatrix();
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), p.aa.data());
    for (int k = 0; k < 3; ++k) p.t[k] = r.translation(k);
    return p;
  }
  Rigid3d ToRigid() const {
    double Rm[9];
    ceres::AngleAxisToRotationMatrix(aa.data(), ceres::ColumnMajorAdapter3x3(Rm));
    return Rigid3d(Eigen::Matrix3d(Eigen::Map<const Eigen::Matrix3d>(Rm)),
                   Eigen::Vector3d(t[0], t[1], t[2]));
  }
};

}  // namespace

Result<RigCalibrationResult> CalibrateRig(const std::vector<RigCameraInput>& cameras,
                                          const std::vector<BoardObservation>& observations,
                                          const RigCalibrationOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return Status::InvalidArgument("rig calibration options: " + e);
  }
  const int nc = static_cast<int>(cameras.size());
  if (nc == 0) return Status::InvalidArgument("rig calibration: no cameras");
  const ChessboardSpec& board = options.board;
  const std::vector<Eigen::Vector3d> corners_in_board = board.CornersInBoard();

  // Observations per camera, keyed by frame.
  std::vector<std::map<int, const BoardObservation*>> by_camera(nc);
  for (const BoardObservation& o : observations) {
    if (o.camera < 0 || o.camera >= nc) {
      return Status::InvalidArgument("observation '" + o.name + "' names camera index " +
                                     std::to_string(o.camera) + " of " + std::to_string(nc));
    }
    if (static_cast<int>(o.corners.size()) != board.num_corners()) {
      return Status::InvalidArgument("observation '" + o.name + "' has " +
                                     std::to_string(o.corners.size()) + " corners, the board " +
                                     std::to_string(board.num_corners()));
    }
    if (!by_camera[o.camera].emplace(o.frame, &o).second) {
      return Status::InvalidArgument("camera " + std::to_string(cameras[o.camera].id.value) +
                                     " has two observations of frame " + std::to_string(o.frame));
    }
  }

  // Each camera's board views as correspondences (frame order), for Zhang and for the
  // final residuals.
  std::vector<std::vector<ViewCorrespondences>> views_of(nc);
  for (int c = 0; c < nc; ++c) {
    for (const auto& [frame, o] : by_camera[c]) {
      ViewCorrespondences v;
      v.view = frame;
      v.name = o->name;
      v.points = corners_in_board;
      v.pixels = o->corners;
      views_of[c].push_back(std::move(v));
    }
  }

  // 1. Zhang per camera.
  ZhangOptions zopts;
  zopts.model = options.model == CameraModelId::kZhangInverse ? CameraModelId::kZhangInverse
                                                              : CameraModelId::kZhang;
  zopts.fix_skew = options.model == CameraModelId::kOpenCV;
  zopts.compute_covariance = false;
  std::vector<std::vector<double>> intrinsics(nc);
  std::vector<std::map<int, Rigid3d>> cam_from_board(nc);
  RigCalibrationResult result;
  for (int c = 0; c < nc; ++c) {
    const std::string cam_name = "camera " + std::to_string(cameras[c].id.value);
    if (static_cast<int>(by_camera[c].size()) < options.min_views_per_camera) {
      return Status::Degenerate(cam_name + ": the board was found in " +
                                std::to_string(by_camera[c].size()) +
                                " images, need >= " + std::to_string(options.min_views_per_camera));
    }
    const std::vector<ViewCorrespondences>& views = views_of[c];
    Result<CalibrationResult> z = CalibrateZhang(views, cameras[c].width, cameras[c].height, zopts);
    if (!z.ok()) return Status::Degenerate(cam_name + ": " + z.status().message());
    const std::vector<double>& p = z->camera.params;
    if (options.model == CameraModelId::kOpenCV) {
      intrinsics[c] = {p[0], p[1], p[3], p[4], p[5], p[6], 0.0, 0.0, 0.0};
    } else {
      intrinsics[c] = p;
    }
    for (size_t i = 0; i < views.size(); ++i)
      cam_from_board[c][views[i].view] = z->cam_from_board[i];
    result.initial_rms_px.push_back(z->rms_px);
  }

  // Reference frame: the lowest frame seen by the most cameras (or the one asked for).
  std::map<int, int> seen_by;
  for (int c = 0; c < nc; ++c)
    for (const auto& [frame, o] : by_camera[c]) ++seen_by[frame];
  int ref = options.reference_frame;
  if (ref < 0) {
    int most = 0;
    for (const auto& [frame, n] : seen_by) {
      if (n > most) {
        most = n;
        ref = frame;
      }
    }
  } else if (!seen_by.count(ref)) {
    return Status::InvalidArgument("reference frame " + std::to_string(ref) +
                                   " was seen by no camera");
  }
  result.reference_frame = ref;

  // 2. Extrinsics by breadth-first chaining through shared frames.
  std::vector<bool> placed(nc, false);
  std::vector<Rigid3d> cam_from_world(nc);
  std::map<int, Rigid3d> world_from_board;
  world_from_board[ref] = Rigid3d();
  std::deque<int> queue;
  for (int c = 0; c < nc; ++c) {
    if (cam_from_board[c].count(ref)) {
      placed[c] = true;
      cam_from_world[c] = cam_from_board[c].at(ref);
      queue.push_back(c);
    }
  }
  auto place_boards = [&](int c) {
    const Rigid3d world_from_cam = cam_from_world[c].Inverse();
    for (const auto& [frame, pose] : cam_from_board[c]) {
      if (!world_from_board.count(frame)) world_from_board[frame] = world_from_cam * pose;
    }
  };
  while (!queue.empty()) {
    const int c = queue.front();
    queue.pop_front();
    place_boards(c);
    for (int d = 0; d < nc; ++d) {
      if (placed[d]) continue;
      for (const auto& [frame, pose] : cam_from_board[d]) {
        if (world_from_board.count(frame)) {
          cam_from_world[d] = pose * world_from_board.at(frame).Inverse();
          placed[d] = true;
          queue.push_back(d);
          break;
        }
      }
    }
  }
  for (int c = 0; c < nc; ++c) {
    if (!placed[c]) {
      return Status::Degenerate("camera " + std::to_string(cameras[c].id.value) +
                                " shares no board pose with the other cameras: it cannot be "
                                "put in the world frame");
    }
  }

  // 3. Joint bundle adjustment.
  std::vector<PoseParams> cam_params(nc);
  for (int c = 0; c < nc; ++c) cam_params[c] = PoseParams::From(cam_from_world[c]);
  std::map<int, PoseParams> board_params;
  for (const auto& [frame, pose] : world_from_board) board_params[frame] = PoseParams::From(pose);
  ceres::Problem problem;
  for (int c = 0; c < nc; ++c) {
    for (const auto& [frame, o] : by_camera[c]) {
      PoseParams& b = board_params.at(frame);
      for (int k = 0; k < board.num_corners(); ++k) {
        problem.AddResidualBlock(calib_internal::MakeChainedReprojectionCost(
                                     options.model, corners_in_board[k], o->corners[k]),
                                 nullptr, intrinsics[c].data(), cam_params[c].aa.data(),
                                 cam_params[c].t.data(), b.aa.data(), b.t.data());
      }
    }
    if (options.model == CameraModelId::kOpenCV && options.fix_k3) {
      problem.SetManifold(intrinsics[c].data(), new ceres::SubsetManifold(9, {8}));
    }
  }
  problem.SetParameterBlockConstant(board_params.at(ref).aa.data());
  problem.SetParameterBlockConstant(board_params.at(ref).t.data());
  ceres::Solver::Options sopts;
  sopts.linear_solver_type = ceres::SPARSE_SCHUR;
  sopts.max_num_iterations = options.max_iterations;
  sopts.function_tolerance = 1e-14;
  sopts.gradient_tolerance = 1e-14;
  sopts.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(sopts, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    return Status::Degenerate("rig bundle adjustment failed: " + summary.message);
  }

  for (const auto& [frame, p] : board_params) result.world_from_board[frame] = p.ToRigid();
  double sse = 0;
  int n = 0;
  for (int c = 0; c < nc; ++c) {
    Camera cam;
    cam.camera_id = cameras[c].id;
    cam.model_id = options.model;
    cam.width = cameras[c].width;
    cam.height = cameras[c].height;
    cam.params = intrinsics[c];
    cam.cam_from_world = cam_params[c].ToRigid();
    if (std::string e = cam.Validate(); !e.empty()) {
      return Status::Degenerate("camera " + std::to_string(cameras[c].id.value) + ": " + e);
    }
    const std::vector<ViewCorrespondences>& views = views_of[c];
    std::vector<Rigid3d> poses;
    for (const ViewCorrespondences& v : views) {
      poses.push_back(cam.cam_from_world * result.world_from_board.at(v.view));
    }
    std::vector<ViewResidual> res = ComputeViewResiduals(cam, poses, views);
    const double rms = OverallRms(res);
    for (const ViewResidual& r : res) {
      for (const Eigen::Vector2d& d : r.residuals_px) sse += d.squaredNorm();
      n += r.num_points;
    }
    result.camera_num_views.push_back(static_cast<int>(views.size()));
    result.camera_rms_px.push_back(rms);
    result.camera_views.push_back(std::move(res));
    result.rig.cameras.push_back(std::move(cam));
  }
  result.rms_px = n > 0 ? std::sqrt(sse / n) : 0.0;
  return result;
}

nlohmann::json RigCalibrationJson(const RigCalibrationResult& res) {
  nlohmann::json j;
  j["method"] = "rig";
  j["rms_px"] = res.rms_px;
  j["reference_frame"] = res.reference_frame;
  j["cameras"] = nlohmann::json::array();
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    const Camera& cam = res.rig.cameras[c];
    const nlohmann::json intr = CameraParamsJson(cam);
    const Eigen::Vector3d centre = cam.CenterInWorld();
    j["cameras"].push_back({{"id", cam.camera_id.value},
                            {"model", std::string(CameraModelName(cam.model_id))},
                            {"views", res.camera_num_views[c]},
                            {"rms_px", res.camera_rms_px[c]},
                            {"intrinsics", intr},
                            {"center_mm", {centre.x(), centre.y(), centre.z()}}});
  }
  return j;
}

std::string RigCalibrationTable(const RigCalibrationResult& res) {
  std::string out;
  char line[96];
  std::snprintf(line, sizeof(line), "%-8s %6s %10s\n", "camera", "views", "rms_px");
  out += line;
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    std::snprintf(line, sizeof(line), "%-8lld %6d %10.4f\n",
                  static_cast<long long>(res.rig.cameras[c].camera_id.value),
                  res.camera_num_views[c], res.camera_rms_px[c]);
    out += line;
  }
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    out += "camera " + std::to_string(res.rig.cameras[c].camera_id.value) + ":\n" +
           ResidualTable(res.camera_views[c]);
  }
  return out;
}

}  // namespace ocelli
