#include "ocelli/bench/render_benchmark.h"

#include <chrono>
#include <functional>

#include "ocelli/sim/render.h"
#include "ocelli/sim/scenario.h"

namespace ocelli {
namespace {

using Clock = std::chrono::steady_clock;

// Calls `fn(i)` until the budget is spent (at least `min_iters` times); returns calls/s.
double Rate(double seconds, int min_iters, const std::function<void(int)>& fn) {
  const auto t0 = Clock::now();
  int n = 0;
  double elapsed = 0;
  do {
    fn(n++);
    elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  } while (n < min_iters || elapsed < seconds);
  return n / elapsed;
}

}  // namespace

RenderBenchmarkResult RunRenderBenchmark(const RenderBenchmarkOptions& options) {
  RenderBenchmarkResult r;
  const double budget = options.quick ? 0.05 : options.seconds;
  const int min_iters = options.quick ? 3 : 20;
  const Scenario scenario = *BuiltinScenario("paper-circle-xy-3");
  Camera cam = scenario.rig.cameras[0];
  // The ray table is built once per lens; time one build on a lens not yet cached.
  {
    Camera fresh = cam;
    fresh.params[4] += 1e-9 * static_cast<double>(options.seed % 1000 + 1);
    const auto t0 = Clock::now();
    RenderSpheres(fresh, {}, RenderOptions(), nullptr);
    r.ray_table_build_ms = 1e3 * std::chrono::duration<double>(Clock::now() - t0).count();
  }
  // Frames along the motion (not one frame again and again).
  std::vector<std::vector<SphereInstance>> frames;
  for (int k = 0; k < 64; ++k) frames.push_back(scenario.Frame(k * 40).spheres);
  {
    const Eigen::Vector3d c = cam.cam_from_world * frames[0][0].center_in_world;
    const Eigen::Matrix3d K = cam.CalibrationMatrix();
    r.sphere_radius_px = K(0, 0) * frames[0][0].radius_mm / c.z();
  }
  volatile int sink = 0;
  RenderSpheres(cam, {}, RenderOptions(), nullptr);  // builds this lens' table, untimed
  RenderOptions clean = scenario.render;
  clean.noise_sigma = 0;
  r.render_frames_per_s = Rate(budget, min_iters, [&](int i) {
    const cv::Mat img = RenderSpheres(cam, frames[i % frames.size()], clean, nullptr);
    sink = sink + img.data[0];
  });
  RenderOptions noisy = scenario.render;
  noisy.noise_sigma = 1.0;
  std::mt19937_64 rng(options.seed);
  r.render_noisy_frames_per_s = Rate(budget, min_iters, [&](int i) {
    const cv::Mat img = RenderSpheres(cam, frames[i % frames.size()], noisy, &rng);
    sink = sink + img.data[0];
  });
  const Scenario fast = *BuiltinScenario("fast-3");
  std::vector<std::vector<SphereInstance>> fast_frames;
  for (int k = 0; k < 64; ++k) fast_frames.push_back(fast.Frame(k * 7).spheres);
  r.render_blur_frames_per_s = Rate(budget, min_iters, [&](int i) {
    const cv::Mat img = RenderSpheres(cam, fast_frames[i % fast_frames.size()], fast.render, &rng);
    sink = sink + img.data[0];
  });
  const Scenario board = *BuiltinScenario("paper-board");
  r.board_frames_per_s = Rate(budget, options.quick ? 1 : 5, [&](int i) {
    const cv::Mat img = RenderBoard(
        cam, board.board, board.board_poses[i % board.board_poses.size()], board.render, &rng);
    sink = sink + img.data[0];
  });
  r.memset_frames_per_s = Rate(budget, min_iters, [&](int i) {
    cv::Mat img(cam.height, cam.width, CV_8U, cv::Scalar(12 + (i & 1)));
    sink = sink + img.data[img.total() - 1];
  });
  return r;
}

}  // namespace ocelli
