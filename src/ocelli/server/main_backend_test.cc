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

}  // namespace
}  // namespace ocelli
