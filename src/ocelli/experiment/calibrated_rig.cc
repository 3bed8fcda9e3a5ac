#include "ocelli/experiment/calibrated_rig.h"

#include <cmath>

#include "ocelli/calib/board_detector.h"
#include "ocelli/calib/board_views.h"
#include "ocelli/calib/rig_calibration.h"
#include "ocelli/calib/world_frame.h"
#include "ocelli/geometry/triangulation.h"

namespace ocelli {

Result<BoardRig> CalibrateRigFromBoardImages(const std::string& frame_folder,
                                             const ChessboardSpec& board,
                                             const BoardRigOptions& options) {
  BoardDetectorOptions dopts;
  dopts.board = board;
  Result<RigBoardViews> found = DetectRigBoardViews(frame_folder, dopts);
  if (!found.ok()) return found.status();
  BoardRig out;
  out.views = static_cast<int>(found->observations.size());
  Rig rig;
  if (options.method == BoardRigMethod::kZhang) {
    RigCalibrationOptions ropts;
    ropts.board = board;
    ropts.model = CameraModelId::kZhang;
    ropts.reference_frame = options.world_frame;
    Result<RigCalibrationResult> r = CalibrateRig(found->cameras, found->observations, ropts);
    if (!r.ok()) return r.status();
    rig = r->rig;
    out.rms_px = r->rms_px;
  } else {
    const std::vector<Eigen::Vector3d> model = board.CornersInBoard();
    double ss = 0;
    int n = 0;
    for (size_t c = 0; c < found->cameras.size(); ++c) {
      std::vector<ViewCorrespondences> views;
      int world_view = -1;
      for (const BoardObservation& o : found->observations) {
        if (o.camera != static_cast<int>(c)) continue;
        if (o.frame == options.world_frame) world_view = static_cast<int>(views.size());
        views.push_back({o.frame, o.name, model, o.corners});
      }
      if (world_view < 0) {
        return Status::Degenerate("camera " + std::to_string(found->cameras[c].id.value) +
                                  " did not see the board of frame " +
                                  std::to_string(options.world_frame));
      }
      // The world view first: it initialises the intrinsics (Tsai's two stages).
      std::swap(views[0], views[world_view]);
      TsaiOptions topts;
      topts.sensor = options.tsai_sensor;
      topts.solver = TsaiSolver::kCeres;
      topts.objective = TsaiObjective::kDistortedImage;
      topts.compute_covariance = false;
      Result<CalibrationResult> t =
          CalibrateTsai(views, found->cameras[c].width, found->cameras[c].height, topts);
      if (!t.ok()) {
        return Status(t.status().code(), "camera " + std::to_string(found->cameras[c].id.value) +
                                             ": Tsai: " + t.status().message());
      }
      Camera cam = t->camera;
      cam.camera_id = found->cameras[c].id;
      cam.cam_from_world = t->cam_from_board[0];  // world = the board of the world frame
      rig.cameras.push_back(cam);
      for (const ViewResidual& v : t->views) {
        ss += v.rms_px * v.rms_px * v.num_points;
        n += v.num_points;
      }
    }
    out.rms_px = n > 0 ? std::sqrt(ss / n) : 0;
  }

  // The world step: the world frame's board corners triangulated with the rig, aligned
  // with the floor board's (as `ocelli calibrate world --board-images`).
  std::vector<int> cams;
  std::vector<const BoardObservation*> views;
  for (const BoardObservation& o : found->observations) {
    if (o.frame != options.world_frame) continue;
    const int c = rig.IndexOf(found->cameras[o.camera].id);
    if (c < 0) continue;
    cams.push_back(c);
    views.push_back(&o);
  }
  if (cams.size() < 2) return Status::Degenerate("the world frame's board is seen by < 2 cameras");
  const std::vector<Eigen::Vector3d> floor = FloorBoardCornersInWorld(board);
  std::vector<Eigen::Vector3d> measured, known;
  for (int k = 0; k < board.num_corners(); ++k) {
    std::vector<Matrix34d> P;
    std::vector<Eigen::Vector2d> xy;
    for (size_t i = 0; i < cams.size(); ++i) {
      P.push_back(rig.cameras[cams[i]].cam_from_world.ToMatrix3x4());
      xy.push_back(rig.cameras[cams[i]].CamFromImg(views[i]->corners[k]));
    }
    Result<Eigen::Vector3d> X = TriangulateDlt(P, xy);
    if (!X.ok()) continue;
    measured.push_back(*X);
    known.push_back(floor[k]);
  }
  Result<PointAlignment> a = AlignPoints(measured, known);
  if (!a.ok()) return a.status();
  out.world_fit_rms_mm = a->rms_mm;
  out.rig = TransformRig(rig, a->target_from_source,
                         std::string(options.method == BoardRigMethod::kZhang ? "Zhang" : "Tsai") +
                             " from the board images; world: the floor board of frame " +
                             std::to_string(options.world_frame));
  return out;
}

}  // namespace ocelli
