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
#include "ocelli/sim/board_views.h"
#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {

using nlohmann::json;

namespace {

constexpr int kCoverageCols = 16, kCoverageRows = 12;
constexpr size_t kMaxResidualsPerCamera = 1500;  // for the page's plot

json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The reference view (frame 0) lies face up with its centre on the world origin, axes
// along the world's: the world of the calibrated rig is that board pose, by convention.
Rigid3d WorldFromReferenceBoard(const ChessboardSpec& b) {
  return Rigid3d(Eigen::Quaterniond::Identity(), -BoardCentreInBoard(b));
}

struct PlannedView {
  int frame = 0;
  Rigid3d world_from_board;
  std::vector<int> cameras;  // indices into the rig
};

// How docs/calibration.md says to take the views: the reference pose first; poses in
// the common volume seen by at least two cameras (extrinsics; many depths along each
// camera's axis separate focal length from distance); close, strongly tilted views that
// fill each camera's image (intrinsics). Interleaved, so that every prefix of the plan
// already serves every camera.
std::vector<PlannedView> PlanViews(const Rig& rig, const ChessboardSpec& board, uint64_t seed) {
  const int n_shared = 100, n_close = 20;
  const double max_oblique_deg = 65;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d centre = BoardCentreInBoard(board);
  auto seen_by = [&](const Rigid3d& p) {
    std::vector<int> cams;
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      if (CameraSeesBoard(rig.cameras[c], board, p, max_oblique_deg))
        cams.push_back(static_cast<int>(c));
    return cams;
  };
  std::vector<PlannedView> shared;
  const Rigid3d reference = WorldFromReferenceBoard(board);
  shared.push_back({0, reference, seen_by(reference)});
  for (int k = 1, tries = 0; k < n_shared && tries < 100 * n_shared; ++tries) {
    const Eigen::Vector3d at((2 * u(rng) - 1) * 250, (2 * u(rng) - 1) * 250, -150 + 350 * u(rng));
    const Eigen::Quaterniond R =
        RandomBoardTilt(rng, 0, 40) *
        Eigen::Quaterniond(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
    const Rigid3d pose(R, at - R * centre);
    std::vector<int> cams = seen_by(pose);
    if (cams.size() < 2) continue;
    shared.push_back({k++, pose, cams});
  }
  std::vector<std::vector<PlannedView>> close(rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& cam = rig.cameras[c];
    const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
    const double fx = cam.CalibrationMatrix()(0, 0);
    for (int k = 0, tries = 0; k < n_close && tries < 200 * n_close; ++tries) {
      const double z = 400 + 200 * u(rng);
      const Eigen::Vector3d at((u(rng) - 0.5) * cam.width * z / fx,
                               (u(rng) - 0.5) * cam.height * z / fx, z);
      // Board +z towards the camera: flip about x, turn, then tilt.
      const Eigen::Quaterniond R =
          RandomBoardTilt(rng, 30, 55) *
          Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())) *
          Eigen::Quaterniond(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
      const Rigid3d pose = world_from_cam * Rigid3d(R, at - R * centre);
      if (!CameraSeesBoard(cam, board, pose, max_oblique_deg)) continue;
      close[c].push_back({1000 * static_cast<int>(c + 1) + k++, pose, {static_cast<int>(c)}});
    }
  }
  std::vector<PlannedView> plan;
  size_t s = 0, k = 0;
  while (s < shared.size() || k < static_cast<size_t>(n_close)) {
    if (s < shared.size()) plan.push_back(shared[s++]);
    for (int extra = 0; extra < 4 && s < shared.size() && s % 5 != 0; ++extra)
      plan.push_back(shared[s++]);
    for (auto& c : close)
      if (k < c.size()) plan.push_back(c[k]);
    ++k;
  }
  return plan;
}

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

}  // namespace

struct CalibrationSession::Impl {
  Rig rig;  // the cameras (and, simulated, the truth the board is rendered through)
  bool simulated = false;
  std::string out_dir;
  ChessboardSpec board;
  std::vector<PlannedView> plan;

  std::mutex mutex;  // guards everything below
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

  void Capture(int count);
  void Run(const std::string& method);
};

CalibrationSession::CalibrationSession(const Rig& rig, const std::string& scenario,
                                       const std::string& out_dir)
    : impl_(std::make_unique<Impl>()) {
  impl_->rig = rig;
  impl_->out_dir = out_dir;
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

void CalibrationSession::Impl::Capture(int count) {
  if (plan.empty()) plan = PlanViews(rig, board, 2);
  BoardDetectorOptions dopts;
  dopts.board = board;
  dopts.use_sb = false;  // the classic detector finds rendered boards; SB is slow
  RenderOptions ro;
  ro.background = 40;
  ro.noise_sigma = 1.0;
  ro.supersamples_per_axis = 4;
  std::mt19937_64 rng(99 + next_view);
  for (int i = 0; i < count; ++i) {
    PlannedView view;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (next_view >= plan.size()) break;
      view = plan[next_view++];
    }
    for (int c : view.cameras) {
      const Camera& cam = rig.cameras[c];
      const cv::Mat img = RenderBoard(cam, board, view.world_from_board, ro, &rng);
      Result<BoardDetection> det = DetectBoard(img, dopts);
      std::lock_guard<std::mutex> lock(mutex);
      if (!det.ok()) {
        ++views_not_found;
        continue;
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
          {c, view.frame,
           "camera " + std::to_string(cam.camera_id.value) + " view " + std::to_string(view.frame),
           det->corners});
    }
    std::lock_guard<std::mutex> lock(mutex);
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
                                 : "live cameras"},
          {"can_capture", s.simulated},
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
    if (!s.simulated) {
      return Status::Unavailable(
          "calibration: capturing board views from live cameras needs their full "
          "frames at the main, which the nodes do not send yet; calibrate with "
          "`ocelli calibrate rig` from recorded images");
    }
    int count = 1;
    if (body.contains("count")) {
      if (!body["count"].is_number_integer() || body["count"].get<int>() < 1 ||
          body["count"].get<int>() > 1000) {
        return Status::InvalidArgument("capture: count must be an integer in 1..1000");
      }
      count = body["count"].get<int>();
    }
    s.job = "capturing";
    s.job_done = 0;
    s.job_total = count;
    s.worker = std::thread([&s, count] { s.Capture(count); });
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
