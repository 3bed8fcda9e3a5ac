// The control app's backend over the cluster's Main: its snapshot API (status(),
// latest(), thumbnail()) for reading, SendControl() for the nodes' detection parameters
// (camera_stage.*) and camera settings, a Recorder for recordings, and a
// CalibrationSession (calibration_session.h) for calibrating the rig from the page.
//
// Life cycle: made before the main starts, Attach(main) once it listens, OnFrame() as
// the main's sink hook for every processed frame set (the processing thread), Detach()
// before the main stops, Finished() once the run's files are written. Between Detach and
// destruction it still answers with the last status, so the page can download
// recordings after a run; the run reads `stopping` until Finished, so whoever waits
// for `finished` finds the files on disk.
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/cluster/main_node.h"
#include "ocelli/pipeline/camera_stage.h"
#include "ocelli/pipeline/main_stage.h"
#include "ocelli/pipeline/tracker.h"
#include "ocelli/server/calibration_session.h"
#include "ocelli/server/control_backend.h"
#include "ocelli/server/control_server.h"
#include "ocelli/server/recorder.h"

namespace ocelli {

struct MainBackendOptions {
  Rig rig;
  double frame_rate_hz = 30;   // of the frame sets (recordings)
  std::string recordings_dir;  // NAME.csv, .trc, .c3d
  // The camera-stage options the nodes start with (what GET /api/parameters shows
  // until the page changes them).
  CameraStageOptions camera_stage;
  // The main stage's options: a rig applied from the calibration panel restarts the
  // main stage with these and the new rig.
  MainStageOptions main_stage;
  // Simulator scenario of the run (builtin:NAME or a file), empty for live cameras:
  // with it, calibration captures render the board in the simulated cameras.
  std::string scenario;
  std::function<void()> request_stop;  // ends the run (POST /api/run stop)
  // Where live frames go (ControlServer::Publish); called on the processing thread.
  std::function<void(std::shared_ptr<const LiveFrame>)> publish;
};

class MainBackend : public ControlBackend {
 public:
  explicit MainBackend(const MainBackendOptions& options);
  ~MainBackend() override;

  void Attach(Main* main);
  void Detach();
  // `written`: how writing the run's files went (tracks, truth, status); an error is
  // shown as the run's state `failed` with its message.
  void Finished(const Status& written);
  // The main's sink hook: never blocks on the server or the disk.
  void OnFrame(const AssembledSet& set, const TrackedSet& tracked);

  nlohmann::json StatusJson() override;
  nlohmann::json RigJson() override;
  nlohmann::json ParametersJson() override;
  Result<nlohmann::json> SetParameters(const nlohmann::json& values) override;
  Result<nlohmann::json> SetCameraSettings(int64_t camera, const nlohmann::json& settings) override;
  Result<nlohmann::json> RunAction(const std::string& action) override;
  Result<nlohmann::json> StartRecording(const std::string& name) override;
  Result<nlohmann::json> StopRecording() override;
  nlohmann::json RecordingsJson() override;
  Result<DownloadFile> RecordingFile(const std::string& name, const std::string& format) override;
  Result<ImageBytes> Thumbnail(int64_t camera) override;
  Result<nlohmann::json> CameraView(int64_t camera) override;
  nlohmann::json CalibrationJson() override;
  Result<nlohmann::json> CalibrationAction(const std::string& action,
                                           const nlohmann::json& body) override;

 private:
  // The 2-D detections of one camera in one frame set (for drawing over thumbnails).
  struct Detection2d {
    float u_px, v_px, radius_px;
    int64_t track_id;
  };
  struct RecentFrame {
    int64_t sequence = -1;
    std::map<int64_t, std::vector<Detection2d>> detections;  // by camera id
    std::shared_ptr<const LiveFrame> frame;
  };
  static constexpr size_t kRecentFrames = 128;

  std::optional<NodeId> NodeOfCamera(int64_t camera);
  // A live capture for the calibration session: every online camera's full frame.
  Result<GrabbedFrame> GrabFrame();
  // The whole tracker settings file from the page (PUT /api/parameters tracker_yaml):
  // detection and 2-D tracking to the nodes, the rest restarts the main's 3-D tracker.
  Result<nlohmann::json> SetTrackerSettings(const nlohmann::json& text);
  // A new main stage from the next frame set; returns the first marker ID it gives.
  // main_mutex_ held, main_ set.
  int64_t RestartMainStage(const Rig& rig, const MainStageOptions& options);
  // The rig in force: the run's, or the one applied from the calibration panel.
  std::shared_ptr<const Rig> CurrentRig();

  MainBackendOptions options_;
  Recorder recorder_;
  std::unique_ptr<CalibrationSession> calibration_;

  std::mutex main_mutex_;  // guards main_ and the fields below it
  Main* main_ = nullptr;
  bool stopped_ = false;
  bool finished_ = false;  // the run's files written (or failed: finish_error_)
  std::string finish_error_;
  MainStatus last_status_;  // at Detach
  int64_t detached_wall_ns_ = 0;
  TrackerOptions tracker_;  // the settings in force (the shortcuts: QuickParameters)
  std::map<int64_t, uint64_t> controls_sent_;          // by node
  std::map<int64_t, nlohmann::json> camera_settings_;  // last requested, by camera
  std::string last_parameter_change_;

  std::mutex rig_mutex_;  // guards rig_
  std::shared_ptr<const Rig> rig_;
  std::atomic<int64_t> max_marker_id_{0};  // the highest marker ID output so far

  std::mutex recent_mutex_;
  std::array<RecentFrame, kRecentFrames> recent_;
  std::map<int64_t, nlohmann::json> last_view_;  // by camera: the newest with its frame set
};

}  // namespace ocelli
