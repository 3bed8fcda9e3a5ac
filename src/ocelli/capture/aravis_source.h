// Real cameras through Aravis (GigE Vision and USB3 Vision, GenICam): one source, several
// cameras, one trigger per frame set, as in the papers: a software trigger to the
// primary (the first camera), the others following it. Followers either listen to a
// hardware input cabled to the primary's strobe output (follower_trigger "Line0" ..
// "Line3", the exact synchronisation), or, for a rig without trigger cables, get their
// own software trigger right after the primary's ("Software": within a millisecond or so
// on one PC, not exposure-exact).
//
// Each trigger drains stale buffers first, so a late frame can never be taken for the
// next trigger's. A camera that delivers nothing within timeout_ms reports a non-ok
// status for that trigger (naming the camera and the device); after
// reopen_after_failures such triggers in a row it is closed and then reopened, at most
// once a second, until it answers again (a cable pulled and plugged back, a camera
// power-cycled). The other cameras go on meanwhile.
//
// Aravis' built-in fake camera ("Fake_1", enable_fake_interface) and the GigE Vision
// simulator arv-fake-gv-camera-0.8 stand in for real cameras in the tests.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ocelli/capture/frame_source.h"

namespace ocelli {

struct AravisCameraSpec {
  std::string device_id;  // as `ocelli cameras list` prints it (arv_get_device_id)
  CameraId camera_id;
};

struct AravisSourceOptions {
  std::vector<AravisCameraSpec> cameras;      // the first is the primary
  std::string follower_trigger = "Software";  // or the followers' input line: "Line0".."Line3"
  int width = 0, height = 0;                  // region of interest from (0, 0); 0 = full sensor
  double exposure_us = 0;                     // > 0: set; 0: keep the camera's
  double gain_db = -1;                        // >= 0: set
  int buffers = 8;                            // stream buffers per camera
  int timeout_ms = 1000;                      // per trigger and camera
  int reopen_after_failures = 3;
  bool enable_fake_interface = false;  // Aravis' in-process fake camera "Fake_1"

  std::string Validate() const;
};

// A camera Aravis can see: its id to open it by, and what it says it is.
struct AravisDeviceInfo {
  std::string device_id, protocol, vendor, model, serial, address;
};

std::vector<AravisDeviceInfo> ListAravisDevices(bool enable_fake_interface);

class AravisSource : public FrameSource {
 public:
  // Opens and configures every camera (Mono8, trigger mode, region, exposure, gain) and
  // starts acquisition. Fails naming the device if one cannot be opened or configured.
  static Result<std::unique_ptr<AravisSource>> Open(const AravisSourceOptions& options);
  ~AravisSource() override;

  std::vector<CameraId> cameras() const override;
  int64_t num_frames() const override { return -1; }  // live
  std::vector<CapturedFrame> Capture(int64_t sequence) override;
  std::string description() const override;
  // Exposure (auto exposure off), gain, frame rate, on the open camera and kept for
  // reopening; errors name the camera and the setting.
  Status ApplySettings(const CameraSettingsChange& change) override;

  struct Device;  // one open camera (aravis_source.cc)

 private:
  AravisSource() = default;
  AravisSourceOptions options_;
  std::vector<std::unique_ptr<Device>> devices_;
  int64_t start_ns_ = 0;
};

}  // namespace ocelli
