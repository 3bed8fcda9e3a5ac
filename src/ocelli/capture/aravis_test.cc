// Real-camera capture through Aravis, against Aravis' own stand-ins: the in-process fake
// camera ("Fake_1") and the GigE Vision simulator arv-fake-gv-camera-0.8 (aravis-tools),
// a separate process on the loopback interface that the test kills and restarts to play
// a camera that vanishes and comes back.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "ocelli/capture/aravis_source.h"
#include "ocelli/util/time.h"

extern char** environ;

namespace ocelli {
namespace {

constexpr const char* kGvSimulator = "/usr/bin/arv-fake-gv-camera-0.8";

// The fake camera's test pattern moves by one grey level per frame it produces, so
// pixel (0, 0) counts frames: one trigger must give exactly the next one.
TEST(Aravis, FakeCameraOneFramePerSoftwareTrigger) {
  const std::vector<AravisDeviceInfo> devices = ListAravisDevices(true);
  bool found = false;
  for (const auto& d : devices) found = found || d.device_id == "Fake_1";
  ASSERT_TRUE(found) << "Aravis' fake interface lists no Fake_1";
  AravisSourceOptions o;
  o.enable_fake_interface = true;
  o.cameras = {{"Fake_1", CameraId(4)}};
  o.width = 320;
  o.height = 240;
  auto src = AravisSource::Open(o);
  ASSERT_TRUE(src.ok()) << src.status().message();
  EXPECT_EQ((*src)->cameras(), std::vector<CameraId>{CameraId(4)});
  EXPECT_EQ((*src)->num_frames(), -1);
  int prev = -1;
  int64_t prev_ts = 0;
  for (int k = 0; k < 6; ++k) {
    const std::vector<CapturedFrame> f = (*src)->Capture(k);
    ASSERT_EQ(f.size(), 1u);
    ASSERT_TRUE(f[0].status.ok()) << f[0].status.message();
    EXPECT_EQ(f[0].sequence, k);
    ASSERT_EQ(f[0].image.type(), CV_8UC1);
    EXPECT_EQ(f[0].image.size(), cv::Size(320, 240));
    const int v = f[0].image.at<uint8_t>(0, 0);
    if (prev >= 0) {
      EXPECT_EQ(v, (prev + 1) % 256) << "frame " << k;
    }
    EXPECT_GT(f[0].timestamp_ns, prev_ts);
    prev = v;
    prev_ts = f[0].timestamp_ns;
  }
}

// Settings change between captures; the frames report the exposure the camera then has.
TEST(Aravis, SettingsApplyBetweenCaptures) {
  AravisSourceOptions o;
  o.enable_fake_interface = true;
  o.cameras = {{"Fake_1", CameraId(7)}};
  o.exposure_us = 2000;
  auto src = AravisSource::Open(o);
  ASSERT_TRUE(src.ok()) << src.status().message();
  std::vector<CapturedFrame> f = (*src)->Capture(0);
  ASSERT_TRUE(f[0].status.ok()) << f[0].status.message();
  EXPECT_NEAR(f[0].exposure_us, 2000, 1);
  CameraSettingsChange c;
  c.camera_id = CameraId(7);
  c.exposure_us = 5000;
  c.gain_db = 2.0;
  ASSERT_TRUE((*src)->ApplySettings(c).ok());
  f = (*src)->Capture(1);
  ASSERT_TRUE(f[0].status.ok()) << f[0].status.message();
  EXPECT_NEAR(f[0].exposure_us, 5000, 1);
  c.camera_id = CameraId(8);
  EXPECT_EQ((*src)->ApplySettings(c).code(), StatusCode::kNotFound);
}

TEST(Aravis, BadOptionsAndUnknownDevicesAreNamed) {
  AravisSourceOptions o;
  EXPECT_EQ(AravisSource::Open(o).status().code(), StatusCode::kInvalidArgument);
  o.cameras = {{"Fake_1", CameraId(1)}};
  o.follower_trigger = "Line";
  EXPECT_EQ(AravisSource::Open(o).status().code(), StatusCode::kInvalidArgument);
  o.follower_trigger = "Software";
  o.cameras = {{"no-such-camera-xyz", CameraId(1)}};
  auto r = AravisSource::Open(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no-such-camera-xyz"), std::string::npos)
      << r.status().message();
}

pid_t StartGvSimulator(const std::string& serial) {
  pid_t pid = 0;
  std::string a0 = kGvSimulator, a1 = "-i", a2 = "127.0.0.1", a3 = "-s", a4 = serial;
  char* argv[] = {a0.data(), a1.data(), a2.data(), a3.data(), a4.data(), nullptr};
  if (posix_spawn(&pid, kGvSimulator, nullptr, nullptr, argv, environ) != 0) return -1;
  return pid;
}

void Stop(pid_t pid) {
  if (pid <= 0) return;
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

// Captures until a frame of every camera is ok or `seconds` pass; returns whether it did.
bool CaptureUntilAllOk(AravisSource& src, int64_t* seq, double seconds) {
  const int64_t end = MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
  while (MonotonicNs() < end) {
    bool all = true;
    for (const CapturedFrame& f : src.Capture((*seq)++)) all = all && f.status.ok();
    if (all) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Two cameras on one trigger (the in-process fake as primary, the GigE Vision simulator
// following by software trigger). The simulator is killed: its frames fail with its
// name while the primary goes on; restarted, it is reopened and delivers again.
TEST(Aravis, CameraThatVanishesIsNamedTheOthersGoOnAndItComesBack) {
  if (!std::filesystem::exists(kGvSimulator))
    GTEST_SKIP() << kGvSimulator << " not installed (aravis-tools)";
  pid_t gv = StartGvSimulator("OCT1");
  ASSERT_GT(gv, 0);
  AravisSourceOptions o;
  o.enable_fake_interface = true;
  o.cameras = {{"Fake_1", CameraId(1)}, {"127.0.0.1", CameraId(2)}};
  o.timeout_ms = 500;
  o.reopen_after_failures = 2;
  Result<std::unique_ptr<AravisSource>> src = Status::Unavailable("not yet");
  for (int attempt = 0; attempt < 40 && !src.ok(); ++attempt) {  // the simulator starts up
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    src = AravisSource::Open(o);
  }
  ASSERT_TRUE(src.ok()) << src.status().message();
  int64_t seq = 0;
  ASSERT_TRUE(CaptureUntilAllOk(**src, &seq, 5.0));
  for (int k = 0; k < 3; ++k) {
    for (const CapturedFrame& f : (*src)->Capture(seq++))
      EXPECT_TRUE(f.status.ok()) << f.status.message();
  }

  Stop(gv);
  int primary_ok = 0, named = 0;
  for (int k = 0; k < 4; ++k) {
    const std::vector<CapturedFrame> f = (*src)->Capture(seq++);
    ASSERT_EQ(f.size(), 2u);
    primary_ok += f[0].status.ok() ? 1 : 0;
    EXPECT_FALSE(f[1].status.ok());
    named +=
        f[1].status.message().find("camera 2 (device '127.0.0.1')") != std::string::npos ? 1 : 0;
  }
  EXPECT_EQ(primary_ok, 4);
  EXPECT_EQ(named, 4);

  gv = StartGvSimulator("OCT1");
  ASSERT_GT(gv, 0);
  EXPECT_TRUE(CaptureUntilAllOk(**src, &seq, 10.0)) << "the restarted camera was not reopened";
  src->reset();
  Stop(gv);
}

}  // namespace
}  // namespace ocelli
