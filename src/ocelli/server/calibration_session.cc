#include "ocelli/server/calibration_session.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>

#include "ocelli/calib/board_detector.h"
#include "ocelli/calib/calibration_result.h"
#include "ocelli/calib/correspondences.h"
#include "ocelli/calib/tsai.h"
#include "ocelli/io/json_number.h"
#include "ocelli/sim/board_views.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {

using nlohmann::json;

namespace {

constexpr int kCoverageCols = 16, kCoverageRows = 12;
constexpr size_t kMaxResidualsPerCamera = 1500;  // for the page's plot

json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

json CameraJson(const Camera& c) {
  const Eigen::Matrix3d K = c.CalibrationMatrix();
  return {{"id", c.camera_id.value},
          {"model", std::string(CameraModelName(c.model_id))},
          {"params", CameraParamsJson(c)},
          {"fx", K(0, 0)},
          {"fy", K(1, 1)},
          {"cx", K(0, 2)},
          {"cy", K(1, 2)},
          {"center_in_world", Vec(c.CenterInWorld())}};
}

// {"squares_x": 8, "squares_y": 8, "square_mm": 20}: the board a live capture looks for.
Result<ChessboardSpec> BoardFromJson(const json& j) {
  ChessboardSpec b;
  if (!j.is_object()) return Status::InvalidArgument("capture: board must be an object");
  for (const auto& [k, v] : j.items()) {
    if (k == "squares_x" || k == "squares_y") {
      if (!JsonToInteger(v, k == "squares_x" ? &b.squares_x : &b.squares_y, 3, 64))
        return Status::InvalidArgument("capture: board." + k + " must be an integer in 3..64");
    } else if (k == "square_mm") {
      if (!v.is_number() || !(v.get<double>() > 0) || v.get<double>() > 1000)
        return Status::InvalidArgument("capture: board.square_mm must be in (0, 1000]");
      b.square_mm = v.get<double>();
    } else {
      return Status::InvalidArgument("capture: board." + k +
                                     ": unknown (squares_x, squares_y, square_mm)");
    }
  }
  return b;
}

}  // namespace

struct CalibrationSession::Impl {
  Rig rig;  // the cameras (and, simulated, the truth the board is rendered through)
  bool simulated = false;
  std::string out_dir;
  ChessboardSpec board;

  std::mutex mutex;  // guards everything below
  // The simulator's views, planned by the first capture (on the worker) and shown in
  // the status (on the server's thread).
  std::vector<PlannedBoardView> plan;
  size_t next_view = 0;
  std::vector<BoardObservation> observations;
  std::vector<std::vector<int>> coverage;  // per camera, kCoverageRows x kCoverageCols
  std::vector<int> views_per_camera;
  int views_not_found = 0;
  std::string job;  // "", "capturing", "calibrating"
  int job_done = 0, job_total = 0;
  std::string last_error;
  std::string method;
  json result;  // of the last run (null before)
  std::optional<Rig> calibrated;
  std::optional<Rig> applied;
  std::string applied_path;
  std::thread worker;

  void Join() {
    if (worker.joinable()) worker.join();
  }

  FrameGrabber grabber;  // live cameras (no scenario)

  void Capture(int count);
  void CaptureLive(int count, int interval_ms);
  // One camera's image of capture `frame`: the board detected, its coverage counted.
  void AddView(size_t camera_index, int frame, const cv::Mat& image);
  void Run(const std::string& method);
};

CalibrationSession::CalibrationSession(const Rig& rig, const std::string& scenario,
                                       const std::string& out_dir, FrameGrabber grabber)
    : impl_(std::make_unique<Impl>()) {
  impl_->rig = rig;
  impl_->out_dir = out_dir;
  impl_->grabber = std::move(grabber);
  if (!scenario.empty()) {
    Result<Scenario> s = LoadScenario(scenario);
    if (s.ok()) {
      impl_->simulated = true;
      impl_->board = s->board;
    }
  }
  impl_->coverage.assign(rig.cameras.size(), std::vector<int>(kCoverageRows * kCoverageCols, 0));
  impl_->views_per_camera.assign(rig.cameras.size(), 0);
}

CalibrationSession::~CalibrationSession() { impl_->Join(); }

std::optional<Rig> CalibrationSession::applied_rig() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->applied;
}

std::optional<Rig> CalibrationSession::calibrated_rig() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->calibrated;
}

void CalibrationSession::Impl::AddView(size_t c, int frame, const cv::Mat& img) {
  BoardDetectorOptions dopts;
  dopts.board = board;
  // The classic detector finds rendered boards; SB is slow, and a live board held still
  // in front of a marker camera is as sharp as a rendered one.
  dopts.use_sb = false;
  const Camera& cam = rig.cameras[c];
  Result<BoardDetection> det = DetectBoard(img, dopts);
  std::lock_guard<std::mutex> lock(mutex);
  if (!det.ok()) {
    ++views_not_found;
    return;
  }
  // Coverage: the cells of the image under the board's corner grid.
  const int cols = board.inner_cols(), rows = board.num_corners() / cols;
  std::vector<cv::Point> hull;
  for (int idx : {0, cols - 1, rows * cols - 1, (rows - 1) * cols}) {
    const Eigen::Vector2d& p = det->corners[idx];
    hull.emplace_back(static_cast<int>(p.x() / cam.width * kCoverageCols * 8),
                      static_cast<int>(p.y() / cam.height * kCoverageRows * 8));
  }
  cv::Mat mask = cv::Mat::zeros(kCoverageRows * 8, kCoverageCols * 8, CV_8U);
  cv::fillConvexPoly(mask, hull, cv::Scalar(1));
  for (int r = 0; r < kCoverageRows; ++r) {
    for (int q = 0; q < kCoverageCols; ++q) {
      if (cv::countNonZero(mask(cv::Rect(q * 8, r * 8, 8, 8))) > 16)
        ++coverage[c][r * kCoverageCols + q];
    }
  }
  ++views_per_camera[c];
  observations.push_back(
      {static_cast<int>(c), frame,
       "camera " + std::to_string(cam.camera_id.value) + " view " + std::to_string(frame),
       det->corners});
}

void CalibrationSession::Impl::Capture(int count) {
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (plan.empty()) {
      plan = InterleaveBoardViews(PlanBoardViews(rig, board, BoardViewDesign(), 2),
                                  rig.cameras.size());
    }
  }
  RenderOptions ro;
  ro.background = 40;
  ro.noise_sigma = 1.0;
  ro.supersamples_per_axis = 4;
  std::mt19937_64 rng(99 + next_view);
  for (int i = 0; i < count; ++i) {
    PlannedBoardView view;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (next_view >= plan.size()) break;
      view = plan[next_view++];
    }
    for (int c : view.cameras) {
      AddView(c, view.frame, RenderBoard(rig.cameras[c], board, view.world_from_board, ro, &rng));
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++job_done;
  }
  std::lock_guard<std::mutex> lock(mutex);
  job.clear();
}

void CalibrationSession::Impl::CaptureLive(int count, int interval_ms) {
  for (int i = 0; i < count; ++i) {
    if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(interval_ms));
    Result<GrabbedFrame> g = grabber();
    if (!g.ok()) {
      std::lock_guard<std::mutex> lock(mutex);
      last_error = "capture: " + g.status().message();
      break;
    }
    int frame = 0;
    {
      std::lock_guard<std::mutex> lock(mutex);
      frame = static_cast<int>(next_view++);  // one board pose per capture
    }
    std::string wrong_size;
    for (const auto& [id, image] : g->images) {
      const int c = rig.IndexOf(id);
      if (c < 0) continue;
      const Camera& cam = rig.cameras[c];
      if (image.cols != cam.width || image.rows != cam.height || image.type() != CV_8U) {
        wrong_size += (wrong_size.empty() ? "" : "; ") + std::string("camera ") +
                      std::to_string(id.value) + " sent " + std::to_string(image.cols) + "x" +
                      std::to_string(image.rows) + ", the rig has " + std::to_string(cam.width) +
                      "x" + std::to_string(cam.height);
        continue;
      }
      AddView(c, frame, image);
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (!wrong_size.empty()) last_error = "capture: " + wrong_size;
    ++job_done;
  }
  std::lock_guard<std::mutex> lock(mutex);
  job.clear();
}

void CalibrationSession::Impl::Run(const std::string& m) {
  std::vector<BoardObservation> obs;
  {
    std::lock_guard<std::mutex> lock(mutex);
    obs = observations;
  }
  std::vector<RigCameraInput> inputs;
  for (const Camera& c : rig.cameras) inputs.push_back({c.camera_id, c.width, c.height});
  const Rigid3d world_from_ref = WorldFromReferenceBoard(board);
  const Rigid3d ref_from_world = world_from_ref.Inverse();
  Rig out;
  std::vector<double> rms(rig.cameras.size(), 0);
  std::vector<int> nviews(rig.cameras.size(), 0);
  std::vector<std::vector<ViewResidual>> residuals(rig.cameras.size());
  double total_rms = 0;
  std::string error;
  if (m == "zhang") {
    RigCalibrationOptions opts;
    opts.board = board;
    opts.reference_frame = 0;
    Result<RigCalibrationResult> r = CalibrateRig(inputs, obs, opts);
    if (!r.ok()) {
      error = r.status().message();
    } else {
      out = r->rig;
      // The calibrated world is the reference board; the convention puts that board's
      // centre on the world origin.
      for (Camera& c : out.cameras) c.cam_from_world = c.cam_from_world * ref_from_world;
      rms = r->camera_rms_px;
      nviews = r->camera_num_views;
      residuals = r->camera_views;
      total_rms = r->rms_px;
    }
  } else {
    // Tsai per camera on all its views (several views share the intrinsics), the
    // reference view first so that its pose is the camera's pose in the world.
    double sse = 0;
    size_t n = 0;
    for (size_t c = 0; c < rig.cameras.size() && error.empty(); ++c) {
      std::vector<ViewCorrespondences> views;
      for (const BoardObservation& o : obs) {
        if (o.camera != static_cast<int>(c)) continue;
        ViewCorrespondences v;
        v.view = o.frame;
        v.name = o.name;
        for (int k = 0; k < board.num_corners(); ++k) v.points.push_back(board.CornerInBoard(k));
        v.pixels = o.corners;
        if (o.frame == 0) {
          views.insert(views.begin(), v);
        } else {
          views.push_back(v);
        }
      }
      if (views.empty() || views.front().view != 0) {
        error = "camera " + std::to_string(rig.cameras[c].camera_id.value) +
                " has not seen the reference view (capture it first)";
        break;
      }
      TsaiOptions topts;
      topts.sensor.ncx = topts.sensor.nfx = rig.cameras[c].width;
      topts.sensor.dx_mm = topts.sensor.dy_mm = 0.0074;  // a nominal pixel pitch
      topts.solver = TsaiSolver::kCeres;
      topts.objective = TsaiObjective::kDistortedImage;
      topts.compute_covariance = false;
      Result<CalibrationResult> r =
          CalibrateTsai(views, rig.cameras[c].width, rig.cameras[c].height, topts);
      if (!r.ok()) {
        error = "camera " + std::to_string(rig.cameras[c].camera_id.value) + ": " +
                r.status().message();
        break;
      }
      Camera cam = r->camera;
      cam.camera_id = rig.cameras[c].camera_id;
      cam.cam_from_world = r->cam_from_board.front() * ref_from_world;
      out.cameras.push_back(cam);
      rms[c] = r->rms_px;
      nviews[c] = static_cast<int>(views.size());
      residuals[c] = r->views;
      for (const ViewResidual& v : r->views) {
        sse += v.rms_px * v.rms_px * v.num_points;
        n += v.num_points;
      }
    }
    total_rms = n > 0 ? std::sqrt(sse / n) : 0;
  }
  std::lock_guard<std::mutex> lock(mutex);
  job.clear();
  if (!error.empty()) {
    last_error = m + ": " + error;
    return;
  }
  json cams = json::array();
  for (size_t c = 0; c < out.cameras.size(); ++c) {
    json cj = CameraJson(out.cameras[c]);
    cj["rms_px"] = rms[c];
    cj["views"] = nviews[c];
    // Residual vectors (projected - observed) at the observed corners, for the plot.
    json res = json::array();
    size_t total = 0;
    for (const ViewResidual& v : residuals[c]) total += v.residuals_px.size();
    const size_t step = std::max<size_t>(1, total / kMaxResidualsPerCamera);
    size_t i = 0;
    for (const ViewResidual& v : residuals[c]) {
      for (const Eigen::Vector2d& r : v.residuals_px) {
        if (i++ % step == 0) res.push_back({r.x(), r.y()});
      }
    }
    cj["residuals_px"] = res;
    // Against the rig in use: how far the new calibration moves each camera.
    const Camera& now = rig.cameras[c];
    const Eigen::Matrix3d K0 = now.CalibrationMatrix(), K1 = out.cameras[c].CalibrationMatrix();
    cj["vs_rig_in_use"] = {
        {"fx_rel", K1(0, 0) / K0(0, 0) - 1},
        {"fy_rel", K1(1, 1) / K0(1, 1) - 1},
        {"cx_px", K1(0, 2) - K0(0, 2)},
        {"cy_px", K1(1, 2) - K0(1, 2)},
        {"center_mm", (out.cameras[c].CenterInWorld() - now.CenterInWorld()).norm()}};
    cams.push_back(cj);
  }
  method = m;
  result = {{"method", m}, {"rms_px", total_rms}, {"cameras", cams}, {"observations", obs.size()}};
  calibrated = out;
  last_error.clear();
}

json CalibrationSession::ToJson() {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mutex);
  json cams = json::array();
  for (size_t c = 0; c < s.rig.cameras.size(); ++c) {
    int covered = 0;
    for (int v : s.coverage[c]) covered += v > 0;
    cams.push_back({{"id", s.rig.cameras[c].camera_id.value},
                    {"width", s.rig.cameras[c].width},
                    {"height", s.rig.cameras[c].height},
                    {"views", s.views_per_camera[c]},
                    {"coverage", s.coverage[c]},
                    {"coverage_fraction", double(covered) / (kCoverageRows * kCoverageCols)}});
  }
  return {{"source", s.simulated ? "simulator: the board rendered through the scenario's cameras"
                     : s.grabber ? "live cameras: one full frame of each per capture"
                                 : "none: this run has no cameras to capture from"},
          {"can_capture", s.simulated || static_cast<bool>(s.grabber)},
          {"methods", {"zhang", "tsai"}},
          {"board",
           {{"squares_x", s.board.squares_x},
            {"squares_y", s.board.squares_y},
            {"square_mm", s.board.square_mm}}},
          {"coverage_grid", {{"cols", kCoverageCols}, {"rows", kCoverageRows}}},
          {"captures", s.next_view},
          {"planned_captures", s.plan.empty() ? json() : json(s.plan.size())},
          {"board_views", s.observations.size()},
          {"views_not_found", s.views_not_found},
          {"cameras", cams},
          {"job", s.job.empty() ? json() : json(s.job)},
          {"job_done", s.job_done},
          {"job_total", s.job_total},
          {"error", s.last_error},
          {"result", s.result},
          {"applied", s.applied.has_value()},
          {"applied_path", s.applied_path}};
}

Result<json> CalibrationSession::Action(const std::string& action, const json& body) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  if (!s.job.empty()) return Status::Unavailable("calibration: " + s.job + " is under way");
  lock.unlock();
  s.Join();
  lock.lock();
  if (action == "capture") {
    if (!s.simulated && !s.grabber) {
      return Status::Unavailable("capture: this run has no cameras to capture board views from");
    }
    int count = 1;
    if (body.contains("count")) {
      if (!JsonToInteger(body["count"], &count, 1, 1000)) {
        return Status::InvalidArgument("capture: count must be an integer in 1..1000");
      }
    }
    int interval_ms = 500;  // time to move the board to the next pose
    if (body.contains("interval_ms")) {
      if (!JsonToInteger(body["interval_ms"], &interval_ms, 0, 60000)) {
        return Status::InvalidArgument("capture: interval_ms must be an integer in 0..60000");
      }
    }
    if (body.contains("board")) {
      if (!s.observations.empty() || s.simulated) {
        return Status::InvalidArgument(
            "capture: the board can only be set before the first view (and not for the "
            "simulator, whose board is the scenario's)");
      }
      Result<ChessboardSpec> b = BoardFromJson(body["board"]);
      if (!b.ok()) return b.status();
      s.board = *b;
    }
    s.job = "capturing";
    s.job_done = 0;
    s.job_total = count;
    s.last_error.clear();
    if (s.simulated) {
      s.worker = std::thread([&s, count] { s.Capture(count); });
    } else {
      s.worker = std::thread([&s, count, interval_ms] { s.CaptureLive(count, interval_ms); });
    }
    return json{{"job", "capturing"}, {"count", count}};
  }
  if (action == "run") {
    std::string m = "zhang";
    if (body.contains("method")) {
      if (!body["method"].is_string())
        return Status::InvalidArgument("run: method must be a string");
      m = body["method"].get<std::string>();
    }
    if (m != "zhang" && m != "tsai")
      return Status::InvalidArgument("run: method '" + m + "' is neither zhang nor tsai");
    if (s.observations.empty()) return Status::Unavailable("run: capture board views first");
    s.job = "calibrating";
    s.job_done = 0;
    s.job_total = 1;
    s.worker = std::thread([&s, m] { s.Run(m); });
    return json{{"job", "calibrating"}, {"method", m}};
  }
  if (action == "apply") {
    if (!s.calibrated) return Status::Unavailable("apply: run a calibration first");
    std::string path;
    if (!s.out_dir.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(s.out_dir, ec);
      if (ec) return Status::IoError(s.out_dir + ": " + ec.message());
      path = s.out_dir + "/calibrated-rig.yaml";
      if (Status st = WriteRig(path, *s.calibrated); !st.ok()) return st;
    }
    s.applied = s.calibrated;
    s.applied_path = path;
    return json{{"applied", true}, {"path", path}};
  }
  if (action == "reset") {
    s.next_view = 0;
    s.observations.clear();
    for (auto& c : s.coverage) std::fill(c.begin(), c.end(), 0);
    std::fill(s.views_per_camera.begin(), s.views_per_camera.end(), 0);
    s.views_not_found = 0;
    s.result = nullptr;
    s.calibrated.reset();
    s.last_error.clear();
    return json{{"reset", true}};
  }
  return Status::NotFound("calibration action '" + action + "': capture, run, apply, reset");
}

}  // namespace ocelli
