// The whole rig from rendered board images: the simulator's 4-camera paper rig (truth),
// boards rendered through it as a careful user would show them, detected, calibrated;
// compared with the truth.
#include "ocelli/calib/rig_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include "ocelli/calib/board_detector.h"
#include "ocelli/sim/board_views.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {
namespace {

// The views of docs/calibration.md ("How to take the views"): sim/board_views.h.
using ViewDesign = BoardViewDesign;
using PlannedFrame = PlannedBoardView;
std::vector<PlannedFrame> PlanViews(const Rig& rig, const ViewDesign& d, uint64_t seed) {
  return PlanBoardViews(rig, ChessboardSpec(), d, seed);
}

std::vector<RigCameraInput> Inputs(const Rig& rig) {
  std::vector<RigCameraInput> cameras;
  for (const Camera& cam : rig.cameras) cameras.push_back({cam.camera_id, cam.width, cam.height});
  return cameras;
}

struct Rendered {
  std::vector<BoardObservation> obs;
  int not_found = 0;
  double corner_rms_px = 0;  // per axis, detected vs projected truth, over every corner
  double worst_view_px = 0;  // the worst view's per-axis RMS
};

// Every planned (frame, camera) rendered (1 grey level of noise, as the paper-board
// scenario) and detected with the default detector (cornerSubPix + model fit).
Rendered RenderAndDetect(const Rig& truth, const std::vector<PlannedFrame>& plan,
                         int supersamples) {
  const ChessboardSpec board;
  BoardDetectorOptions dopts;
  dopts.use_sb = false;  // the classic detector finds these; SB's exhaustive search is slow
  RenderOptions ro;
  ro.background = 40;
  ro.noise_sigma = 1.0;
  ro.supersamples_per_axis = supersamples;
  std::mt19937_64 rng(99);
  Rendered r;
  double sse = 0;
  int n = 0;
  for (const PlannedFrame& f : plan) {
    for (int c : f.cameras) {
      const Camera& cam = truth.cameras[c];
      const cv::Mat img = RenderBoard(cam, board, f.world_from_board, ro, &rng);
      Result<BoardDetection> det = DetectBoard(img, dopts);
      if (!det.ok()) {
        ++r.not_found;
        continue;
      }
      double view_sse = 0;
      for (int k = 0; k < board.num_corners(); ++k) {
        const Eigen::Vector2d uv = *cam.ImgFromWorld(f.world_from_board * board.CornerInBoard(k));
        view_sse += (det->corners[k] - uv).squaredNorm();
      }
      sse += view_sse;
      n += board.num_corners();
      r.worst_view_px = std::max(r.worst_view_px, std::sqrt(view_sse / (2 * board.num_corners())));
      r.obs.push_back(
          {c, f.frame, "cam" + std::to_string(c) + "/" + std::to_string(f.frame), det->corners});
    }
  }
  r.corner_rms_px = n > 0 ? std::sqrt(sse / (2 * n)) : 0;
  return r;
}

struct Bounds {
  double f_rel;      // fx, fy relative
  double c_px;       // cx, cy
  double centre_mm;  // camera centre in the reference board frame
};

// Truth: the simulator's rig. Our world is the board at the reference frame (0), so the
// truth is expressed there: cam_from_board_ref = cam_from_world * world_from_board_ref.
void CheckAgainstTruth(const Rig& truth, const Rigid3d& world_from_ref,
                       const RigCalibrationResult& res, const Bounds& b, const char* label) {
  ASSERT_EQ(res.rig.cameras.size(), truth.cameras.size());
  Eigen::Matrix3Xd est_c(3, truth.cameras.size()), tru_c(3, truth.cameras.size());
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const Camera& est = res.rig.cameras[c];
    const Camera& tru = truth.cameras[c];
    est_c.col(c) = est.CenterInWorld();
    tru_c.col(c) = (tru.cam_from_world * world_from_ref).Inverse().translation;
    const double centre_err = (est_c.col(c) - tru_c.col(c)).norm();
    std::printf(
        "%s camera %zu: %d views, rms %.4f px, fx %+.4f %% fy %+.4f %% cx %+.3f px "
        "cy %+.3f px, centre error %.4f mm\n",
        label, c, res.camera_num_views[c], res.camera_rms_px[c],
        100 * (est.params[0] / tru.params[0] - 1), 100 * (est.params[1] / tru.params[1] - 1),
        est.params[2] - tru.params[2], est.params[3] - tru.params[3], centre_err);
    EXPECT_NEAR(est.params[0], tru.params[0], b.f_rel * tru.params[0]) << "camera " << c;
    EXPECT_NEAR(est.params[1], tru.params[1], b.f_rel * tru.params[1]) << "camera " << c;
    EXPECT_NEAR(est.params[2], tru.params[2], b.c_px) << "camera " << c;
    EXPECT_NEAR(est.params[3], tru.params[3], b.c_px) << "camera " << c;
    EXPECT_LT(centre_err, b.centre_mm) << "camera " << c;
  }
  // For information: the rig's own shape, after the rigid motion that best aligns the
  // centres (removes the uncertainty of the world frame, the one reference board pose).
  const Eigen::Matrix4d M = Eigen::umeyama(est_c, tru_c, false);
  double aligned = 0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    aligned = std::max(
        aligned,
        (M.topLeftCorner<3, 3>() * est_c.col(c) + M.topRightCorner<3, 1>() - tru_c.col(c)).norm());
  }
  std::printf("%s: worst centre error after rigid alignment %.4f mm\n", label, aligned);
}

// The bound: intrinsics within 0.1 % of truth (the principal point within 0.5 px, the
// same fraction of the image), camera centres within 0.1 mm, from rendered images.
// Measured (this seed): f within 0.004 %, principal point within 0.15 px, centres within
// 0.05 mm, corners 0.012 px per axis. Over 7 view plans (seeds 1-7) of the same design:
// f within 0.009 %, principal point within 0.2 px, centres within 0.02-0.10 mm (the
// worst, seed 4, at 0.099 mm: the centre bound has little margin; f and c have 10x). A
// wrong corner order or a broken chain of poses would be off by centimetres,
// cornerSubPix alone (0.04-0.05 px) by 0.2-0.3 mm.
//
// Built with a sanitizer (OCELLI_SANITIZED: cmake/Sanitizers.cmake) it runs a smaller
// problem: rendering and detection run 10-20x slower there, and the full one took longer
// than ctest's 20 minutes under ASan. The smaller one still goes through every step the
// sanitizers are for (render, detect, calibrate, compare) with bounds of its own,
// measured on it; the tight bounds are the normal build's.
#ifdef OCELLI_SANITIZED
constexpr bool kSmallProblem = true;
#else
constexpr bool kSmallProblem = false;
#endif

TEST(RigCalibration, FourCameraPaperRigFromRenderedBoards) {
  const Rig truth = PaperRig();
  ViewDesign design;
  if (kSmallProblem) {
    design.n_close = 8;
    design.n_shared = 40;
  }
  const std::vector<PlannedFrame> plan = PlanViews(truth, design, 2);
  const auto t0 = std::chrono::steady_clock::now();
  const Rendered r = RenderAndDetect(truth, plan, kSmallProblem ? 2 : 4);
  const auto t1 = std::chrono::steady_clock::now();
  std::printf(
      "%zu board views detected, %d not found; corner error %.4f px per axis (worst "
      "view %.4f); render + detect %.1f s\n",
      r.obs.size(), r.not_found, r.corner_rms_px, r.worst_view_px,
      std::chrono::duration<double>(t1 - t0).count());
  ASSERT_GE(r.obs.size(), kSmallProblem ? 130u : 300u);
  EXPECT_LT(r.corner_rms_px, kSmallProblem ? 0.05 : 0.02);
  RigCalibrationOptions opts;
  opts.reference_frame = 0;
  Result<RigCalibrationResult> res = CalibrateRig(Inputs(truth), r.obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  // The small problem (143 views at 2x2 samples, corners 0.03 px), measured with GCC: f
  // within 0.013 %, principal point within 1.1 px, centres within 0.18 mm; still far
  // from the centimetres of a wrong corner order or a broken chain of poses.
  const Bounds bounds = kSmallProblem ? Bounds{1e-3, 2.0, 0.5} : Bounds{1e-3, 0.5, 0.1};
  CheckAgainstTruth(truth, plan[0].world_from_board, *res, bounds, "rendered");
  for (double rms : res->camera_rms_px) EXPECT_LT(rms, kSmallProblem ? 0.08 : 0.03);
}

// The algorithm alone: the same rig and views, the corners projected through the true
// cameras (no rendering), with Gaussian noise of `sigma` px per axis. Noise-free, the
// bundle adjustment must return the truth itself (1e-7 relative, 1e-4 mm).
void ProjectedCornersCase(double sigma, const Bounds& b) {
  const Rig truth = PaperRig();
  const ChessboardSpec board;
  const std::vector<PlannedFrame> plan = PlanViews(truth, ViewDesign{}, 2);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 1);
  std::vector<BoardObservation> obs;
  for (const PlannedFrame& f : plan) {
    for (int c : f.cameras) {
      BoardObservation o{c, f.frame, "", {}};
      for (int k = 0; k < board.num_corners(); ++k) {
        const Eigen::Vector2d uv =
            *truth.cameras[c].ImgFromWorld(f.world_from_board * board.CornerInBoard(k));
        o.corners.push_back(uv + sigma * DrawVector2(noise, rng));
      }
      obs.push_back(std::move(o));
    }
  }
  RigCalibrationOptions opts;
  opts.reference_frame = 0;
  Result<RigCalibrationResult> res = CalibrateRig(Inputs(truth), obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  const std::string label = "projected corners (" + std::to_string(sigma) + " px noise)";
  CheckAgainstTruth(truth, plan[0].world_from_board, *res, b, label.c_str());
  // The whole camera: a world point projects where the true camera puts it.
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const Eigen::Vector3d p_world_ref(30, 50, 40);  // in the reference board frame
    const Eigen::Vector2d a = *res->rig.cameras[c].ImgFromWorld(p_world_ref);
    const Eigen::Vector2d e =
        *truth.cameras[c].ImgFromWorld(plan[0].world_from_board * p_world_ref);
    EXPECT_LT((a - e).norm(), sigma == 0 ? 1e-6 : 0.05) << c;
  }
}

TEST(RigCalibration, FourCameraPaperRigFromExactCornersIsExact) {
  ProjectedCornersCase(0.0, {1e-7, 1e-4, 1e-4});
}

// 0.01 px: about what the detector achieves on the rendered boards. The reference board
// pose's own noise (its 4 x 49 corners seen from 1.2 m) alone moves the centres by
// 0.03-0.1 mm at this noise: the world frame is one board pose.
TEST(RigCalibration, FourCameraPaperRigFromNoisyCorners) {
  ProjectedCornersCase(0.01, {1e-3, 0.5, 0.1});
}

TEST(RigCalibration, TooFewViewsAndDisconnectedCamerasAreErrors) {
  const Rig truth = PaperRig();
  ViewDesign d;
  d.n_shared = 6;
  d.n_close = 3;
  const Rendered r = RenderAndDetect(truth, PlanViews(truth, d, 3), 4);
  // Camera 3 keeps only 2 views.
  std::vector<BoardObservation> obs;
  int kept3 = 0;
  for (const auto& o : r.obs) {
    if (o.camera == 3 && ++kept3 > 2) continue;
    obs.push_back(o);
  }
  Result<RigCalibrationResult> a = CalibrateRig(Inputs(truth), obs, {});
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("camera 3"), std::string::npos) << a.status().message();
  // Camera 2 sees frames no other camera sees: renumber its frames.
  obs = r.obs;
  for (auto& o : obs) {
    if (o.camera == 2) o.frame += 100000;
  }
  Result<RigCalibrationResult> b = CalibrateRig(Inputs(truth), obs, {});
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(b.status().message().find("camera 2"), std::string::npos) << b.status().message();
}

}  // namespace
}  // namespace ocelli
