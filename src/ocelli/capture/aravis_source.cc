#include "ocelli/capture/aravis_source.h"

#include <arv.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <optional>

#include "ocelli/util/time.h"

namespace ocelli {

namespace {

constexpr int64_t kReopenIntervalNs = 1'000'000'000;

std::string TakeError(GError** e) {
  std::string m = (e && *e) ? (*e)->message : "unknown error";
  g_clear_error(e);
  return m;
}

void EnableFakeInterface(bool enable) {
  if (!enable) return;
  static std::once_flag once;
  std::call_once(once, [] { arv_enable_interface("Fake"); });
}

std::string Safe(const char* s) { return s ? s : ""; }

}  // namespace

struct AravisSource::Device {
  AravisCameraSpec spec;
  bool primary = false;
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  int failures = 0;
  int64_t last_open_attempt_ns = 0;
  std::string last_error;
  // This camera's settings (from the options, then from ApplySettings), applied at
  // every open; exposure_read_us is what the camera reports after setting it.
  double exposure_us = 0, frame_rate_hz = 0;  // 0: keep the camera's
  std::optional<double> gain_db;
  double exposure_read_us = 0;

  std::string Name() const {
    return "camera " + std::to_string(spec.camera_id.value) + " (device '" + spec.device_id + "')";
  }
  bool open() const { return camera != nullptr && stream != nullptr; }

  void Close() {
    if (camera) arv_camera_stop_acquisition(camera, nullptr);
    if (stream) g_object_unref(stream);
    if (camera) g_object_unref(camera);
    stream = nullptr;
    camera = nullptr;
  }
  ~Device() { Close(); }

  // Opens and configures the camera; on failure everything is released again.
  Status Open(const AravisSourceOptions& o) {
    last_open_attempt_ns = MonotonicNs();
    GError* e = nullptr;
    camera = arv_camera_new(spec.device_id.c_str(), &e);
    if (!camera) return Status::NotFound(Name() + ": cannot open: " + TakeError(&e));
    auto fail = [&](const std::string& what) {
      Status s = Status::InvalidArgument(Name() + ": " + what + ": " + TakeError(&e));
      Close();
      return s;
    };
    arv_camera_set_pixel_format(camera, ARV_PIXEL_FORMAT_MONO_8, &e);
    if (e) return fail("pixel format Mono8");
    if (o.width > 0 && o.height > 0) {
      arv_camera_set_region(camera, 0, 0, o.width, o.height, &e);
      if (e) return fail("region " + std::to_string(o.width) + "x" + std::to_string(o.height));
    }
    if (Status s = ApplySettings(); !s.ok()) {
      Close();
      return s;
    }
    // Frame-start trigger: software on the primary; the followers on their input line
    // (or software, see the header).
    const std::string source = primary ? "Software" : o.follower_trigger;
    arv_camera_set_trigger(camera, source.c_str(), &e);
    if (e) return fail("trigger source " + source);
    stream = arv_camera_create_stream(camera, nullptr, nullptr, &e);
    if (!stream) return fail("stream");
    const guint payload = arv_camera_get_payload(camera, &e);
    if (e) return fail("payload size");
    for (int k = 0; k < o.buffers; ++k)
      arv_stream_push_buffer(stream, arv_buffer_new(payload, nullptr));
    arv_camera_start_acquisition(camera, &e);
    if (e) return fail("start acquisition");
    failures = 0;
    return Status::Ok();
  }

  // Exposure, gain, frame rate as held (< 0 or 0 exposure: keep the camera's).
  Status ApplySettings() {
    GError* e = nullptr;
    auto failed = [&](const std::string& what) {
      return Status::InvalidArgument(Name() + ": " + what + ": " + TakeError(&e));
    };
    if (exposure_us > 0) {
      if (arv_camera_is_exposure_auto_available(camera, nullptr)) {
        arv_camera_set_exposure_time_auto(camera, ARV_AUTO_OFF, &e);
        if (e) return failed("exposure auto off");
      }
      arv_camera_set_exposure_time(camera, exposure_us, &e);
      if (e) return failed("exposure " + std::to_string(exposure_us) + " us");
    }
    if (gain_db) {
      arv_camera_set_gain(camera, *gain_db, &e);
      if (e) return failed("gain " + std::to_string(*gain_db) + " dB");
    }
    if (frame_rate_hz > 0) {
      arv_camera_set_frame_rate(camera, frame_rate_hz, &e);
      if (e) return failed("frame rate " + std::to_string(frame_rate_hz) + " Hz");
    }
    exposure_read_us = arv_camera_get_exposure_time(camera, &e);
    if (e) {
      g_clear_error(&e);
      exposure_read_us = exposure_us;
    }
    return Status::Ok();
  }

  // Buffers delivered since the last trigger are stale: give them back unread.
  void Drain() {
    if (!stream) return;
    while (ArvBuffer* b = arv_stream_try_pop_buffer(stream)) arv_stream_push_buffer(stream, b);
  }

  Status Trigger() {
    GError* e = nullptr;
    arv_camera_software_trigger(camera, &e);
    if (e) return Status::Unavailable(Name() + ": software trigger: " + TakeError(&e));
    return Status::Ok();
  }

  // Waits for this trigger's frame until deadline_ns (monotonic).
  Status Pop(int64_t deadline_ns, int timeout_ms, cv::Mat* image, int64_t* timestamp_ns) {
    const int64_t left_us = std::max<int64_t>(0, (deadline_ns - MonotonicNs()) / 1000);
    ArvBuffer* b = arv_stream_timeout_pop_buffer(stream, static_cast<guint64>(left_us));
    if (!b)
      return Status::Unavailable(Name() + ": no frame within " + std::to_string(timeout_ms) +
                                 " ms");
    Status s;
    if (arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS) {
      s = Status::Unavailable(Name() + ": damaged frame (Aravis buffer status " +
                              std::to_string(static_cast<int>(arv_buffer_get_status(b))) + ")");
    } else if (arv_buffer_get_image_pixel_format(b) != ARV_PIXEL_FORMAT_MONO_8) {
      s = Status::InvalidArgument(Name() + ": frame is not Mono8");
    } else {
      size_t size = 0;
      const void* data = arv_buffer_get_data(b, &size);
      const int w = arv_buffer_get_image_width(b), h = arv_buffer_get_image_height(b);
      if (w <= 0 || h <= 0 || size < static_cast<size_t>(w) * h) {
        s = Status::InvalidArgument(Name() + ": frame of " + std::to_string(size) + " bytes for " +
                                    std::to_string(w) + "x" + std::to_string(h));
      } else {
        // A copy: the buffer goes back to the stream at once.
        image->create(h, w, CV_8UC1);
        std::memcpy(image->data, data, static_cast<size_t>(w) * h);
        const guint64 sys = arv_buffer_get_system_timestamp(b);
        *timestamp_ns = sys > 0 ? static_cast<int64_t>(sys) : WallNs();
      }
    }
    arv_stream_push_buffer(stream, b);
    return s;
  }
};

std::string AravisSourceOptions::Validate() const {
  if (cameras.empty()) return "aravis source: no cameras";
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].device_id.empty())
      return "aravis source: camera " + std::to_string(i) + " has no device id";
    for (size_t j = 0; j < i; ++j) {
      if (cameras[j].device_id == cameras[i].device_id)
        return "aravis source: device '" + cameras[i].device_id + "' twice";
      if (cameras[j].camera_id == cameras[i].camera_id) {
        return "aravis source: camera id " + std::to_string(cameras[i].camera_id.value) + " twice";
      }
    }
  }
  const bool line = follower_trigger.size() == 5 && follower_trigger.rfind("Line", 0) == 0 &&
                    follower_trigger[4] >= '0' && follower_trigger[4] <= '9';
  if (follower_trigger != "Software" && !line) {
    return "aravis source: follower_trigger must be Software or LineN, got '" + follower_trigger +
           "'";
  }
  if ((width > 0) != (height > 0) || width < 0 || height < 0)
    return "aravis source: width and height go together";
  if (buffers < 2) return "aravis source: buffers must be >= 2";
  if (timeout_ms < 1) return "aravis source: timeout_ms must be >= 1";
  if (reopen_after_failures < 1) return "aravis source: reopen_after_failures must be >= 1";
  return "";
}

std::vector<AravisDeviceInfo> ListAravisDevices(bool enable_fake_interface) {
  EnableFakeInterface(enable_fake_interface);
  arv_update_device_list();
  std::vector<AravisDeviceInfo> out;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    out.push_back({Safe(arv_get_device_id(i)), Safe(arv_get_device_protocol(i)),
                   Safe(arv_get_device_vendor(i)), Safe(arv_get_device_model(i)),
                   Safe(arv_get_device_serial_nbr(i)), Safe(arv_get_device_address(i))});
  }
  return out;
}

Result<std::unique_ptr<AravisSource>> AravisSource::Open(const AravisSourceOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return Status::InvalidArgument(e);
  EnableFakeInterface(options.enable_fake_interface);
  std::unique_ptr<AravisSource> src(new AravisSource());
  src->options_ = options;
  for (size_t i = 0; i < options.cameras.size(); ++i) {
    auto d = std::make_unique<Device>();
    d->spec = options.cameras[i];
    d->primary = i == 0;
    d->exposure_us = options.exposure_us;
    if (options.gain_db >= 0) d->gain_db = options.gain_db;
    if (Status s = d->Open(options); !s.ok()) return s;
    src->devices_.push_back(std::move(d));
  }
  src->start_ns_ = WallNs();
  return src;
}

AravisSource::~AravisSource() = default;

std::vector<CameraId> AravisSource::cameras() const {
  std::vector<CameraId> ids;
  for (const auto& d : devices_) ids.push_back(d->spec.camera_id);
  return ids;
}

std::string AravisSource::description() const {
  std::string s = "aravis:";
  for (size_t i = 0; i < devices_.size(); ++i) s += (i ? "," : "") + devices_[i]->spec.device_id;
  return s;
}

Status AravisSource::ApplySettings(const CameraSettingsChange& change) {
  for (auto& d : devices_) {
    if (d->spec.camera_id != change.camera_id) continue;
    const double old_exposure = d->exposure_us, old_rate = d->frame_rate_hz;
    const std::optional<double> old_gain = d->gain_db;
    if (change.exposure_us) d->exposure_us = *change.exposure_us;
    if (change.gain_db) d->gain_db = *change.gain_db;
    if (change.frame_rate_hz) d->frame_rate_hz = *change.frame_rate_hz;
    if (!d->open()) return Status::Ok();  // applied when it is reopened
    Status s = d->ApplySettings();
    if (!s.ok()) {  // keep what the camera had
      d->exposure_us = old_exposure;
      d->gain_db = old_gain;
      d->frame_rate_hz = old_rate;
    }
    return s;
  }
  return Status::NotFound(description() + ": no camera " + std::to_string(change.camera_id.value));
}

std::vector<CapturedFrame> AravisSource::Capture(int64_t sequence) {
  const int64_t now = MonotonicNs();
  // Closed cameras: try again, at most once a second each.
  for (auto& d : devices_) {
    if (!d->open() && now - d->last_open_attempt_ns >= kReopenIntervalNs) {
      const Status s = d->Open(options_);
      if (!s.ok()) d->last_error = s.message();
    }
  }
  for (auto& d : devices_) d->Drain();
  std::vector<Status> trigger(devices_.size());
  for (size_t i = 0; i < devices_.size(); ++i) {
    Device& d = *devices_[i];
    if (!d.open()) continue;
    if (d.primary || options_.follower_trigger == "Software") trigger[i] = d.Trigger();
  }
  const int64_t deadline = MonotonicNs() + int64_t{options_.timeout_ms} * 1'000'000;
  std::vector<CapturedFrame> out(devices_.size());
  for (size_t i = 0; i < devices_.size(); ++i) {
    Device& d = *devices_[i];
    CapturedFrame& f = out[i];
    f.camera_id = d.spec.camera_id;
    f.sequence = sequence;
    if (!d.open()) {
      f.status = Status::Unavailable(d.Name() + ": closed, reopening (" + d.last_error + ")");
      continue;
    }
    f.status = trigger[i].ok() ? d.Pop(deadline, options_.timeout_ms, &f.image, &f.timestamp_ns)
                               : trigger[i];
    if (f.status.ok()) {
      d.failures = 0;
      f.time_s = (f.timestamp_ns - start_ns_) * 1e-9;
      f.exposure_us = d.exposure_read_us;
    } else if (++d.failures >= options_.reopen_after_failures) {
      d.last_error = f.status.message();
      d.Close();
      d.last_open_attempt_ns = MonotonicNs();
    }
  }
  return out;
}

}  // namespace ocelli
