// The backend's own checks (what it refuses before anything reaches a node) and the
// calibration session on the simulator's paper rig: Tsai's method from the page's
// captures against the rig the board was rendered through.
#include "ocelli/server/main_backend.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "ocelli/server/calibration_session.h"
#include "ocelli/sim/board_views.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

using nlohmann::json;

MainBackendOptions PaperOptions() {
  MainBackendOptions o;
  o.rig = PaperRig();
  o.recordings_dir = ::testing::TempDir() + "/main_backend_test_" + std::to_string(::getpid());
  return o;
}

TEST(MainBackend, RefusesBadParametersWithAReasonAndSendsNothing) {
  MainBackend b(PaperOptions());
  const json before = b.ParametersJson()["values"];
  auto code = [&](const json& v) { return b.SetParameters(v).status().code(); };
  EXPECT_EQ(code(json::object()), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.nonsense", 1}}), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.min_radius_px", "big"}}), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.min_radius_px", -1}}), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.fixed_threshold", 12.5}}), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.detector", "magic"}}), StatusCode::kInvalidArgument);
  EXPECT_EQ(code({{"camera_stage.min_radius_px", 50}}), StatusCode::kInvalidArgument);  // > max
  Result<json> r = b.SetParameters({{"camera_stage.detector", "magic"}});
  EXPECT_NE(r.status().message().find("fast, hough"), std::string::npos) << r.status().message();
  // Valid, but no main to send it to: refused, and not taken as in force.
  EXPECT_EQ(code({{"camera_stage.min_radius_px", 3}}), StatusCode::kUnavailable);
  EXPECT_EQ(b.ParametersJson()["values"], before);
  EXPECT_EQ(b.SetCameraSettings(0, {{"exposure_us", -5}}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(b.SetCameraSettings(0, {{"shutter", 5}}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.SetCameraSettings(77, {{"gain_db", 5}}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(b.Thumbnail(77).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(b.StartRecording("x").status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(b.RunAction("explode").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b.RigJson()["cameras"].size(), 4u);
}

// `finished` promises the run's files on disk: between the main's stop and the end of
// writing them the run is `stopping`, and a failed write is `failed` with its reason.
TEST(MainBackend, TheRunIsFinishedOnlyOnceItsFilesAreWritten) {
  auto state = [](MainBackend& b) { return b.StatusJson()["run"]["state"].get<std::string>(); };
  MainBackend b(PaperOptions());
  EXPECT_EQ(state(b), "starting");
  b.Detach();
  EXPECT_EQ(state(b), "stopping");
  EXPECT_TRUE(b.StatusJson()["run"]["error"].is_null());
  b.Finished(Status::Ok());
  EXPECT_EQ(state(b), "finished");
  EXPECT_TRUE(b.StatusJson()["run"]["error"].is_null());

  MainBackend failed(PaperOptions());
  failed.Detach();
  failed.Finished(Status::IoError("/data/run/tracks.csv: No space left on device"));
  EXPECT_EQ(state(failed), "failed");
  EXPECT_EQ(failed.StatusJson()["run"]["error"], "/data/run/tracks.csv: No space left on device");

  // A main that never started (its port taken, say) is not left `starting`.
  MainBackend never(PaperOptions());
  never.Finished(Status::Unavailable("tcp://127.0.0.1:7100: Address already in use"));
  EXPECT_EQ(state(never), "failed");
}

TEST(CalibrationSession, TsaiFromThePagesCapturesRecoversThePaperRig) {
  const Rig truth = PaperRig();
  const std::string dir = ::testing::TempDir() + "/calib_session_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  CalibrationSession session(truth, "builtin:paper-circle-xy-3", dir);
  EXPECT_EQ(session.Action("run", {{"method", "zhang"}}).status().code(),
            StatusCode::kUnavailable);  // nothing captured
  EXPECT_EQ(session.Action("run", {{"method", "dlt"}}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(session.Action("capture", {{"count", 0}}).status().code(),
            StatusCode::kInvalidArgument);
  auto wait_idle = [&] {
    // The job's own progress bounds the wait: it ends when its views are done.
    while (!session.ToJson()["job"].is_null())
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return session.ToJson();
  };
  ASSERT_TRUE(session.Action("capture", {{"count", 60}}).ok());
  EXPECT_EQ(session.Action("capture", {}).status().code(), StatusCode::kUnavailable);  // busy
  json s = wait_idle();
  EXPECT_EQ(s["captures"], 60);
  ASSERT_GT(s["board_views"].get<int>(), 100);
  for (const json& c : s["cameras"]) {
    EXPECT_GE(c["views"].get<int>(), 10) << c.dump();
    EXPECT_GT(c["coverage_fraction"].get<double>(), 0.3) << c["id"];
  }
  ASSERT_TRUE(session.Action("run", {{"method", "tsai"}}).ok());
  s = wait_idle();
  ASSERT_EQ(s["error"], "") << s["error"];
  ASSERT_FALSE(s["result"].is_null());
  // Tsai's model has one radial term where the paper rig's lenses have k1 and k2, and
  // each camera's pose comes from its one reference view (no joint adjustment): the
  // bounds are those of a good Tsai calibration, not of the exact model. Measured (60
  // captures): f within 0.05 %, principal point within 1.5 px, centres within 0.75 mm
  // at 1.2 m, 0.016 px RMS; a wrong pose or corner order would be off by centimetres.
  const json& r = s["result"];
  std::printf("Tsai: rms %.4f px\n", r["rms_px"].get<double>());
  EXPECT_LT(r["rms_px"].get<double>(), 0.05);
  for (const json& c : r["cameras"]) {
    const json& d = c["vs_rig_in_use"];
    std::printf("camera %d: f %+.4f %%, c (%+.3f, %+.3f) px, centre %.3f mm, rms %.4f px\n",
                c["id"].get<int>(), 100 * d["fx_rel"].get<double>(), d["cx_px"].get<double>(),
                d["cy_px"].get<double>(), d["center_mm"].get<double>(), c["rms_px"].get<double>());
    EXPECT_LT(std::abs(d["fx_rel"].get<double>()), 2e-3);
    EXPECT_LT(std::hypot(d["cx_px"].get<double>(), d["cy_px"].get<double>()), 2.5);
    EXPECT_LT(d["center_mm"].get<double>(), 1.5);
  }
  ASSERT_TRUE(session.Action("apply", {}).ok());
  s = session.ToJson();
  EXPECT_TRUE(s["applied"].get<bool>());
  Result<Rig> written = ReadRig(s["applied_path"].get<std::string>());
  ASSERT_TRUE(written.ok()) << written.status().message();
  EXPECT_EQ(written->cameras.size(), 4u);
}

// Live cameras: each capture is one grabbed frame of every camera (what the nodes send
// on a grab), here the board rendered where a careful user holds it, pose after pose of
// the documented view plan; no scenario, so the session knows nothing of the truth.
// Zhang's method and the rig adjustment must recover the rig within the rig
// calibration test's bounds (f 0.1 %, principal point 0.5 px, centres 0.1 mm).
TEST(CalibrationSession, LiveCapturesFromGrabbedFramesRecoverThePaperRig) {
  const Rig truth = PaperRig();
  const ChessboardSpec board;
  const std::vector<PlannedBoardView> plan = InterleaveBoardViews(
      PlanBoardViews(truth, board, BoardViewDesign(), 5), truth.cameras.size());
  size_t next = 0;
  std::mt19937_64 rng(7);
  bool wrong_size = false;
  FrameGrabber grabber = [&]() -> Result<GrabbedFrame> {
    if (next >= plan.size()) return Status::Unavailable("the user went home");
    const PlannedBoardView& v = plan[next];
    GrabbedFrame f;
    f.sequence = static_cast<int64_t>(100 + 7 * next++);
    RenderOptions ro;
    ro.background = 40;
    ro.noise_sigma = 1.0;
    ro.supersamples_per_axis = 4;
    for (int c : v.cameras) {
      f.images.emplace_back(truth.cameras[c].camera_id,
                            RenderBoard(truth.cameras[c], board, v.world_from_board, ro, &rng));
    }
    if (wrong_size) f.images.emplace_back(truth.cameras[0].camera_id, cv::Mat(100, 100, CV_8U));
    return f;
  };
  const std::string dir = ::testing::TempDir() + "/calib_live_" + std::to_string(::getpid());
  CalibrationSession session(truth, "", dir, grabber);
  auto wait_idle = [&] {
    while (!session.ToJson()["job"].is_null())
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return session.ToJson();
  };
  json s = session.ToJson();
  EXPECT_TRUE(s["can_capture"].get<bool>());
  EXPECT_EQ(session.Action("capture", {{"interval_ms", -1}}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(session.Action("capture", {{"board", {{"squares_x", 1}}}}).status().code(),
            StatusCode::kInvalidArgument);
  ASSERT_TRUE(session.Action("capture", {{"count", 1000}, {"interval_ms", 0}}).ok());
  s = wait_idle();
  // Every planned pose captured, then the grabber's refusal reported, not swallowed.
  EXPECT_EQ(s["captures"], plan.size());
  EXPECT_NE(s["error"].get<std::string>().find("the user went home"), std::string::npos)
      << s["error"];
  // The plan keeps a view when the board is inside the image and face-on enough; the
  // detector may still miss a grazing one now and then (3 of 360 here).
  EXPECT_LE(s["views_not_found"].get<int>(), s["board_views"].get<int>() / 50);
  ASSERT_TRUE(session.Action("run", {{"method", "zhang"}}).ok());
  s = wait_idle();
  ASSERT_EQ(s["error"], "") << s["error"];
  const json& r = s["result"];
  std::printf("live Zhang: %zu captures, rms %.4f px\n", plan.size(), r["rms_px"].get<double>());
  for (const json& c : r["cameras"]) {
    const json& d = c["vs_rig_in_use"];
    std::printf("camera %d: f %+.4f %%, c (%+.3f, %+.3f) px, centre %.4f mm\n", c["id"].get<int>(),
                100 * d["fx_rel"].get<double>(), d["cx_px"].get<double>(), d["cy_px"].get<double>(),
                d["center_mm"].get<double>());
    EXPECT_LT(std::abs(d["fx_rel"].get<double>()), 1e-3);
    EXPECT_LT(std::hypot(d["cx_px"].get<double>(), d["cy_px"].get<double>()), 0.5);
    EXPECT_LT(d["center_mm"].get<double>(), 0.1);
  }
  // An image of another size than the rig's camera is named, not fed to the detector.
  ASSERT_TRUE(session.Action("reset", {}).ok());
  next = 0;
  wrong_size = true;
  ASSERT_TRUE(session.Action("capture", {{"count", 1}}).ok());
  s = wait_idle();
  EXPECT_NE(s["error"].get<std::string>().find("camera 0 sent 100x100, the rig has 640x480"),
            std::string::npos)
      << s["error"];
}

}  // namespace
}  // namespace ocelli
