#include "ocelli/bench/detect_benchmark.h"

#include <chrono>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/hough_detector.h"
#include "ocelli/detect/sphere_center.h"
#include "ocelli/sim/synthetic.h"

namespace ocelli {

namespace {

// Frames per second of each method, measured in interleaved rounds: every round runs
// each method over the frames (cycling) for `seconds / rounds`, and a method's figure is
// its best round. Interleaving puts a shared machine's load on all methods alike, and
// the best round is the least disturbed one.
std::vector<double> InterleavedFramesPerSecond(int n_frames, double seconds, int rounds,
                                               const std::vector<std::function<void(int)>>& fns) {
  using Clock = std::chrono::steady_clock;
  for (const auto& fn : fns) {
    for (int i = 0; i < std::min(n_frames, 5); ++i) fn(i);  // warm-up (buffers, caches)
  }
  std::vector<double> best(fns.size(), 0.0);
  const double per_round = seconds / rounds;
  for (int r = 0; r < rounds; ++r) {
    for (size_t m = 0; m < fns.size(); ++m) {
      const auto t0 = Clock::now();
      int64_t done = 0;
      double elapsed = 0;
      while (true) {
        for (int i = 0; i < n_frames; ++i) fns[m](i);
        done += n_frames;
        elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
        if (elapsed >= per_round) break;
      }
      best[m] = std::max(best[m], done / elapsed);
    }
  }
  return best;
}

// The read pass: every pixel read once (the memory limit a detector is measured against).
uint64_t SumOfPixels(const cv::Mat& img) {
  uint64_t total = 0;
  for (int y = 0; y < img.rows; ++y) {
    const uint8_t* p = img.ptr<uint8_t>(y);
    uint32_t row = 0;
    for (int x = 0; x < img.cols; ++x) row += p[x];
    total += row;
  }
  return total;
}

struct Accuracy {
  double se = 0;
  int64_t n = 0, truths = 0, matched = 0, false_pos = 0;
  void Add(const std::vector<Eigen::Vector2d>& found, const std::vector<Eigen::Vector2d>& truth) {
    std::vector<bool> used(found.size(), false);
    for (const Eigen::Vector2d& t : truth) {
      ++truths;
      int best = -1;
      double bd = 3.0;  // a match is within 3 px
      for (size_t k = 0; k < found.size(); ++k) {
        const double d = (found[k] - t).norm();
        if (!used[k] && d < bd) {
          bd = d;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      used[best] = true;
      ++matched;
      se += bd * bd;
      ++n;
    }
    for (bool u : used) false_pos += u ? 0 : 1;
  }
  double Rmse() const { return n ? std::sqrt(se / n) : -1; }
  double Recall() const { return truths ? double(matched) / truths : 0; }
};

}  // namespace

nlohmann::json RunDetectBenchmark(const DetectBenchmarkOptions& options) {
  SyntheticFramesOptions so;
  so.seed = options.seed;
  const Camera cam = SyntheticCamera(so);
  const std::vector<SyntheticFrame> frames = RenderSyntheticFrames(cam, so, options.frames);
  const int n = static_cast<int>(frames.size());
  const int prev_threads = cv::getNumThreads();
  cv::setNumThreads(1);

  BlobDetectorOptions bo;
  bo.min_radius_px = so.min_radius_px - 1;
  bo.max_radius_px = so.max_radius_px + 2;
  HoughDetectorOptions ho;
  ho.min_radius_px = bo.min_radius_px;
  ho.max_radius_px = bo.max_radius_px;
  BlobDetector blob(bo);
  HoughDetector hough(ho);
  std::vector<Detection> dets;
  std::vector<cv::Vec3f> circles;
  const int cv_min_r = static_cast<int>(std::floor(ho.min_radius_px));
  const int cv_max_r = static_cast<int>(std::ceil(ho.max_radius_px));
  auto opencv_hough = [&](const cv::Mat& img) {
    // HOUGH_GRADIENT: Canny (high threshold param1) + gradient voting; param2 is the
    // accumulator threshold. Measured on these frames (100 frames, 300 spheres):
    // 12 -> recall 1.0 with 23 false circles, 16 -> recall 1.0 and none, 20 -> 0.967.
    cv::HoughCircles(img, circles, cv::HOUGH_GRADIENT, 1.0, 2.0 * cv_min_r, 100, 16, cv_min_r,
                     cv_max_r);
  };

  // Accuracy pass (not timed).
  Accuracy acc_fast, acc_blob, acc_hough, acc_cv;
  int64_t fast_false = 0;
  for (const SyntheticFrame& f : frames) {
    std::vector<Eigen::Vector2d> proj, sil, found;
    for (const auto& s : f.spheres) {
      proj.push_back(s.projected_center_px);
      sil.push_back(s.silhouette.centroid_px);
    }
    blob.Detect(f.image, &dets);
    found.clear();
    for (const auto& d : dets) found.push_back(d.uv_px);
    acc_blob.Add(found, sil);
    CorrectSphereCenters(cam, so.sphere_radius_mm, &dets);
    found.clear();
    for (const auto& d : dets) found.push_back(d.uv_px);
    const int64_t fp_before = acc_fast.false_pos;
    acc_fast.Add(found, proj);
    fast_false += acc_fast.false_pos - fp_before;
    hough.Detect(f.image, &dets);
    CorrectSphereCenters(cam, so.sphere_radius_mm, &dets);
    found.clear();
    for (const auto& d : dets) found.push_back(d.uv_px);
    acc_hough.Add(found, proj);
    opencv_hough(f.image);
    found.clear();
    for (const auto& c : circles) found.emplace_back(c[0], c[1]);
    acc_cv.Add(found, proj);
  }

  // Speed on the same frames, the methods interleaved (best of 5 rounds each).
  const double secs = options.seconds;
  volatile uint64_t sink = 0;
  auto read_pass = [&](int i) { sink = sink + SumOfPixels(frames[i].image); };
  const std::vector<double> fps =
      InterleavedFramesPerSecond(n, 4 * secs, 5,
                                 {read_pass, [&](int i) { blob.Detect(frames[i].image, &dets); },
                                  [&](int i) { hough.Detect(frames[i].image, &dets); },
                                  [&](int i) { opencv_hough(frames[i].image); }});
  const double read_fps = fps[0], fast_fps = fps[1], hough_fps = fps[2], cv_fps = fps[3];
  cv::setNumThreads(prev_threads);

  // The sphere-centre correction of the fast detector's detections: the chord iteration
  // against Newton with a numeric Jacobian (the same equations, the same tolerance).
  std::vector<std::vector<Detection>> detected(n);
  size_t total_detections = 0;
  for (int i = 0; i < n; ++i) {
    blob.Detect(frames[i].image, &detected[i]);
    total_detections += detected[i].size();
  }
  SphereCenterOptions chord, newton;
  newton.chord_first = false;
  std::vector<Detection> scratch;
  // The table the camera stage uses, warmed up first: what it costs once every cell
  // the frames touch is solved (the solving is the exact path's cost, once per node).
  SphereCenterTable table(cam);
  for (int i = 0; i < n; ++i) {
    scratch = detected[i];
    CorrectSphereCenters(&table, &scratch);
  }
  const std::vector<double> cps = InterleavedFramesPerSecond(
      n, 2 * secs, 3,
      {[&](int i) {
         scratch = detected[i];
         CorrectSphereCenters(cam, so.sphere_radius_mm, &scratch, chord);
       },
       [&](int i) {
         scratch = detected[i];
         CorrectSphereCenters(cam, so.sphere_radius_mm, &scratch, newton);
       },
       [&](int i) {
         scratch = detected[i];
         CorrectSphereCenters(&table, &scratch);
       }});
  const double per_frame = static_cast<double>(total_detections) / n;

  // Real camera sizes: 2048x1536 frames (f scaled with the width), 20 spheres of 4-25 px,
  // the detector against the read pass of the same frames; with the radius floor these
  // frames need (3 px: a coarse scan of every 4th row) and with the tracker's default
  // floor of 1 px (every row read).
  nlohmann::json large;
  {
    SyntheticFramesOptions lo = so;
    lo.width = 2048;
    lo.height = 1536;
    lo.focal_px = so.focal_px * 2048.0 / so.width;
    lo.spheres_per_frame = 20;
    const Camera lcam = SyntheticCamera(lo);
    const std::vector<SyntheticFrame> lframes =
        RenderSyntheticFrames(lcam, lo, std::max(4, options.frames / 5));
    const int ln = static_cast<int>(lframes.size());
    BlobDetector coarse(bo);
    BlobDetectorOptions every_row = bo;
    every_row.min_radius_px = 1;
    BlobDetector fine(every_row);
    Accuracy acc;
    for (const SyntheticFrame& f : lframes) {
      std::vector<Eigen::Vector2d> sil, found;
      for (const auto& sp : f.spheres) sil.push_back(sp.silhouette.centroid_px);
      coarse.Detect(f.image, &dets);
      for (const auto& d : dets) found.push_back(d.uv_px);
      acc.Add(found, sil);
    }
    auto read_large = [&](int i) { sink = sink + SumOfPixels(lframes[i].image); };
    const std::vector<double> lfps = InterleavedFramesPerSecond(
        ln, 2 * secs, 3,
        {read_large, [&](int i) { coarse.Detect(lframes[i].image, &dets); },
         [&](int i) { fine.Detect(lframes[i].image, &dets); }});
    large["frames"] = ln;
    large["image_px"] = {lo.width, lo.height};
    large["spheres_per_frame"] = lo.spheres_per_frame;
    large["read_pass_frames_per_s"] = lfps[0];
    large["detect_frames_per_s"] = lfps[1];
    large["detect_to_read_pass"] = lfps[0] / lfps[1];
    large["detect_min_radius_1_frames_per_s"] = lfps[2];
    large["detect_min_radius_1_to_read_pass"] = lfps[0] / lfps[2];
    large["recall"] = acc.Recall();
    large["blob_center_rmse_px"] = acc.Rmse();
    large["false_per_frame"] = static_cast<double>(acc.false_pos) / ln;
  }

  nlohmann::json j;
  j["frames"] = n;
  j["image_width_px"] = so.width;
  j["image_height_px"] = so.height;
  j["spheres_per_frame"] = so.spheres_per_frame;
  j["radius_range_px"] = {so.min_radius_px, so.max_radius_px};
  j["noise_sigma_grey"] = so.noise_sigma;
  j["threads"] = 1;
  j["timing"] = "interleaved rounds, best of 5 per method";
  j["detect_frames_per_s"] = fast_fps;
  j["hough_frames_per_s"] = hough_fps;
  j["opencv_hough_frames_per_s"] = cv_fps;
  j["read_pass_frames_per_s"] = read_fps;
  j["speedup_vs_opencv_hough"] = fast_fps / cv_fps;
  j["speedup_vs_hough"] = fast_fps / hough_fps;
  j["read_pass_ratio"] = read_fps / fast_fps;
  j["large_frames"] = large;
  j["sphere_centre_us_per_detection"] = 1e6 / (cps[0] * per_frame);
  j["sphere_centre_newton_us_per_detection"] = 1e6 / (cps[1] * per_frame);
  j["sphere_centre_speedup_vs_newton"] = cps[0] / cps[1];
  j["sphere_centre_table_us_per_detection"] = 1e6 / (cps[2] * per_frame);
  j["sphere_centre_table_speedup_vs_chord"] = cps[2] / cps[0];
  j["sphere_centre_table_nodes_solved"] = table.nodes_solved();
  // Detection with the correction, per frame, against the read pass: the live path (the
  // table), and with the exact solve per detection.
  j["read_pass_ratio_with_centre"] = read_fps * (1.0 / fast_fps + 1.0 / cps[2]);
  j["read_pass_ratio_with_exact_centre"] = read_fps * (1.0 / fast_fps + 1.0 / cps[0]);
  j["center_rmse_px"] = acc_fast.Rmse();
  j["blob_center_rmse_px"] = acc_blob.Rmse();
  j["hough_center_rmse_px"] = acc_hough.Rmse();
  j["opencv_center_rmse_px"] = acc_cv.Rmse();
  j["recall"] = acc_fast.Recall();
  j["hough_recall"] = acc_hough.Recall();
  j["opencv_recall"] = acc_cv.Recall();
  j["false_per_1000_frames"] = 1000.0 * fast_false / n;
  j["hough_false_per_1000_frames"] = 1000.0 * acc_hough.false_pos / n;
  j["opencv_false_per_1000_frames"] = 1000.0 * acc_cv.false_pos / n;
  return j;
}

}  // namespace ocelli
