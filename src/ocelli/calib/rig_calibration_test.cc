// The whole rig from rendered board images: the simulator's 4-camera paper rig (truth),
// boards rendered through it, detected, calibrated; compared with the truth.
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "ocelli/calib/board_detector.h"
#include "ocelli/calib/rig_calibration.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

constexpr double kDeg = M_PI / 180;

// Board poses near the origin, face up, tilted up to 20 degrees and turned, so every
// camera sees the plane in several orientations (Zhang needs them).
std::vector<Rigid3d> BoardPoses(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> tilt(-20, 20), spin(-180, 180), off(-60, 60);
  const ChessboardSpec b;
  const Eigen::Vector3d centre(0.5 * (b.squares_x - 2) * b.square_mm,
                               0.5 * (b.squares_y - 2) * b.square_mm, 0);
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    const double tx = k == 0 ? 0 : tilt(rng), ty = k == 0 ? 0 : tilt(rng), sz = spin(rng);
    const Eigen::Quaterniond R(Eigen::AngleAxisd(ty * kDeg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(tx * kDeg, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(sz * kDeg, Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d at(k == 0 ? 0 : off(rng), k == 0 ? 0 : off(rng), 0.5 * off(rng));
    poses.push_back(Rigid3d(R, at - R * centre));
  }
  return poses;
}

// Boards held in front of one camera (650-850 mm away, face towards it, tilted up to
// 35 degrees, anywhere in the image): the views that pin its intrinsics, as a user
// calibrates each camera with the board close to it before the shared views.
std::vector<Rigid3d> CloseBoardPoses(const Camera& cam, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> tilt(-40, 40), spin(-180, 180), d(700, 900),
      lateral(-0.14, 0.14);
  const ChessboardSpec b;
  const Eigen::Vector3d centre(0.5 * (b.squares_x - 2) * b.square_mm,
                               0.5 * (b.squares_y - 2) * b.square_mm, 0);
  const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
  std::vector<Rigid3d> poses;
  for (int k = 0; k < n; ++k) {
    // Board +z towards the camera: flip about x, then tilt and turn.
    const Eigen::Quaterniond R(Eigen::AngleAxisd(tilt(rng) * kDeg, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(tilt(rng) * kDeg, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(spin(rng) * kDeg, Eigen::Vector3d::UnitZ()));
    const double z = d(rng);
    const Eigen::Vector3d at(lateral(rng) * z, lateral(rng) * z * 0.6, z);
    poses.push_back(world_from_cam * Rigid3d(R, at - R * centre));
  }
  return poses;
}

struct Rendered {
  Rig truth;
  std::map<int, Rigid3d> poses;  // frame -> world_from_board
  std::vector<RigCameraInput> cameras;
  std::vector<BoardObservation> obs;
  int not_found = 0;
};

// Shared frames 0..n_shared-1 are rendered in every camera; camera c's close frames
// (1000 (c + 1) + k) only in camera c.
Rendered RenderAndDetect(int n_shared, int n_close, int supersamples) {
  Rendered r;
  r.truth = PaperRig();
  const std::vector<Rigid3d> shared = BoardPoses(n_shared, 5);
  for (int f = 0; f < n_shared; ++f) r.poses[f] = shared[f];
  BoardDetectorOptions dopts;
  dopts.use_sb = false;  // the classic detector finds these; SB's exhaustive search is slow
  RenderOptions ro;
  ro.background = 40;
  ro.noise_sigma = 1.0;
  ro.supersamples_per_axis = supersamples;
  std::mt19937_64 rng(99);
  for (size_t c = 0; c < r.truth.cameras.size(); ++c) {
    const Camera& cam = r.truth.cameras[c];
    r.cameras.push_back({cam.camera_id, cam.width, cam.height});
    std::vector<std::pair<int, Rigid3d>> frames;
    for (int f = 0; f < n_shared; ++f) frames.emplace_back(f, shared[f]);
    const std::vector<Rigid3d> close = CloseBoardPoses(cam, n_close, 17 + c);
    for (int k = 0; k < n_close; ++k) {
      const int f = 1000 * static_cast<int>(c + 1) + k;
      r.poses[f] = close[k];
      frames.emplace_back(f, close[k]);
    }
    for (const auto& [f, pose] : frames) {
      const cv::Mat img = RenderBoard(cam, dopts.board, pose, ro, &rng);
      Result<BoardDetection> d = DetectBoard(img, dopts);
      if (!d.ok()) {
        ++r.not_found;
        continue;
      }
      r.obs.push_back({static_cast<int>(c), f, "cam" + std::to_string(c) + "/" + std::to_string(f),
                       d->corners});
    }
  }
  return r;
}

// Truth: the simulator's rig. Our world is the board at the reference frame, so the
// truth is expressed there: cam_from_board_ref = cam_from_world * world_from_board_ref.
TEST(RigCalibration, FourCameraPaperRigFromRenderedBoards) {
  const Rendered r = RenderAndDetect(8, 10, 4);
  std::printf("%zu board views detected, %d not found\n", r.obs.size(), r.not_found);
  ASSERT_GE(r.obs.size(), 40u);
  RigCalibrationOptions opts;
  opts.reference_frame = 0;
  Result<RigCalibrationResult> res = CalibrateRig(r.cameras, r.obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  ASSERT_EQ(res->rig.cameras.size(), 4u);
  for (size_t c = 0; c < 4; ++c) {
    const Camera& est = res->rig.cameras[c];
    const Camera& tru = r.truth.cameras[c];
    const Eigen::Vector3d centre_truth =
        (tru.cam_from_world * r.poses.at(0)).Inverse().translation;  // in the reference board frame
    const Eigen::Vector3d centre_est = est.CenterInWorld();
    std::printf("camera %zu: %d views, rms %.4f px (zhang init %.4f) fx %.3f (%.3f) fy %.3f "
                "(%.3f) cx %.3f (%.3f) cy %.3f (%.3f) k1 %.4f (%.4f) centre error %.4f mm\n",
                c, res->camera_num_views[c], res->camera_rms_px[c], res->initial_rms_px[c],
                est.params[0], tru.params[0], est.params[1], tru.params[1], est.params[2],
                tru.params[2], est.params[3], tru.params[3], est.params[4], tru.params[4],
                (centre_est - centre_truth).norm());
    // What 18 rendered views of the 160 mm board allow (see the noisy projected-corner
    // test: the same errors without any rendering); a wrong corner order or a broken
    // chain of poses would be off by centimetres.
    EXPECT_NEAR(est.params[0], tru.params[0], 6e-3 * tru.params[0]) << "camera " << c;
    EXPECT_NEAR(est.params[1], tru.params[1], 6e-3 * tru.params[1]) << "camera " << c;
    EXPECT_NEAR(est.params[2], tru.params[2], 6.0) << "camera " << c;
    EXPECT_NEAR(est.params[3], tru.params[3], 6.0) << "camera " << c;
    EXPECT_LT((centre_est - centre_truth).norm(), 8.0) << "camera " << c;
    EXPECT_LT(res->camera_rms_px[c], 0.2);
  }
}

// The algorithm alone: the same rig and board poses, the corners projected through the
// true cameras (no rendering), with Gaussian noise of `sigma` px per axis. Noise-free,
// the bundle adjustment must return the truth itself (1e-7 relative, 1e-4 mm); with
// 0.05 px (about what cornerSubPix achieves on rendered boards) the errors are those the
// geometry allows (18 views of 49 corners per camera): f ~0.2 %, centre ~1-3 mm.
void ProjectedCornersCase(double sigma, double tol_rel_f, double tol_c_px, double tol_mm) {
  const Rig truth = PaperRig();
  const ChessboardSpec board;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 1);
  std::vector<RigCameraInput> cameras;
  std::vector<BoardObservation> obs;
  const std::vector<Rigid3d> shared = BoardPoses(8, 5);
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const Camera& cam = truth.cameras[c];
    cameras.push_back({cam.camera_id, cam.width, cam.height});
    std::vector<std::pair<int, Rigid3d>> frames;
    for (int f = 0; f < 8; ++f) frames.emplace_back(f, shared[f]);
    const std::vector<Rigid3d> close = CloseBoardPoses(cam, 10, 17 + c);
    for (int k = 0; k < 10; ++k) frames.emplace_back(1000 * static_cast<int>(c + 1) + k, close[k]);
    for (const auto& [f, pose] : frames) {
      BoardObservation o{static_cast<int>(c), f, "", {}};
      bool inside = true;
      for (int k = 0; k < board.num_corners(); ++k) {
        const Eigen::Vector2d uv = *cam.ImgFromWorld(pose * board.CornerInBoard(k));
        inside = inside && cam.InImage(uv);
        o.corners.push_back(uv + sigma * Eigen::Vector2d(noise(rng), noise(rng)));
      }
      if (inside) obs.push_back(o);
    }
  }
  RigCalibrationOptions opts;
  opts.reference_frame = 0;
  Result<RigCalibrationResult> res = CalibrateRig(cameras, obs, opts);
  ASSERT_TRUE(res.ok()) << res.status().message();
  for (size_t c = 0; c < 4; ++c) {
    const Camera& est = res->rig.cameras[c];
    const Camera& tru = truth.cameras[c];
    const double centre_err =
        (est.CenterInWorld() - (tru.cam_from_world * shared[0]).Inverse().translation).norm();
    std::printf("projected corners (%.2f px noise), camera %zu: rms %.4f px fx %.4f (%.4f) cx "
                "%.4f (%.4f) cy %.4f (%.4f) centre error %.5f mm\n",
                sigma, c, res->camera_rms_px[c], est.params[0], tru.params[0], est.params[2],
                tru.params[2], est.params[3], tru.params[3], centre_err);
    EXPECT_NEAR(est.params[0], tru.params[0], tol_rel_f * tru.params[0]) << c;
    EXPECT_NEAR(est.params[1], tru.params[1], tol_rel_f * tru.params[1]) << c;
    EXPECT_NEAR(est.params[2], tru.params[2], tol_c_px) << c;
    EXPECT_NEAR(est.params[3], tru.params[3], tol_c_px) << c;
    EXPECT_LT(centre_err, tol_mm) << c;
    // The whole camera: a world point projects where the true camera puts it.
    const Eigen::Vector3d p_world_ref(30, 50, 40);  // in the reference board frame
    const Eigen::Vector2d a = *est.ImgFromWorld(p_world_ref);
    const Eigen::Vector2d b = *tru.ImgFromWorld(shared[0] * p_world_ref);
    EXPECT_LT((a - b).norm(), sigma == 0 ? 1e-6 : 0.3) << c;
  }
}

TEST(RigCalibration, FourCameraPaperRigFromExactCornersIsExact) {
  ProjectedCornersCase(0.0, 1e-7, 1e-4, 1e-4);
}

TEST(RigCalibration, FourCameraPaperRigFromNoisyCorners) {
  ProjectedCornersCase(0.05, 4e-3, 4.0, 5.0);
}

TEST(RigCalibration, TooFewViewsAndDisconnectedCamerasAreErrors) {
  const Rendered r = RenderAndDetect(5, 0, 4);
  // Camera 3 keeps only 2 views.
  std::vector<BoardObservation> obs;
  int kept3 = 0;
  for (const auto& o : r.obs) {
    if (o.camera == 3 && ++kept3 > 2) continue;
    obs.push_back(o);
  }
  Result<RigCalibrationResult> a = CalibrateRig(r.cameras, obs, {});
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("camera 3"), std::string::npos) << a.status().message();
  // Camera 2 sees frames no other camera sees: renumber its frames.
  obs = r.obs;
  for (auto& o : obs) {
    if (o.camera == 2) o.frame += 100;
  }
  Result<RigCalibrationResult> b = CalibrateRig(r.cameras, obs, {});
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), StatusCode::kDegenerate);
  EXPECT_NE(b.status().message().find("camera 2"), std::string::npos) << b.status().message();
}

}  // namespace
}  // namespace ocelli
