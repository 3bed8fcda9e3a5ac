// `ocelli bench detect`: the detectors on pre-rendered frames, with same-run baselines.
//
// Frames: 640x480, 3 spheres of 20 mm with image radii 4-25 px, noise sigma = 2 grey
// levels, the papers' camera with mild distortion (synthetic.h). One core: OpenCV's
// own threads are switched off while measuring (cv::setNumThreads(1)).
//
// Fields: detect_frames_per_s (BlobDetector), hough_frames_per_s (HoughDetector, ours),
// opencv_hough_frames_per_s (cv::HoughCircles, HOUGH_GRADIENT, same radius range),
// read_pass_frames_per_s (one read-only pass summing every pixel: the memory-bound
// limit), center_rmse_px (fast + sphere-centre correction vs the true projected
// centre), hough_center_rmse_px, opencv_center_rmse_px (its circles as they come),
// blob_center_rmse_px (fast, uncorrected, vs the silhouette centroid), recall (fast),
// hough_recall, opencv_recall, false_per_1000_frames (fast), and the ratios
// speedup_vs_opencv_hough and read_pass_ratio (read pass / fast: 1 = as fast as reading).
// sphere_centre_us_per_detection (the correction as the pipeline runs it: the chord
// iteration) beside sphere_centre_newton_us_per_detection (Newton alone), and
// read_pass_ratio_with_centre (detection + correction against the read pass).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace ocelli {

struct DetectBenchmarkOptions {
  int frames = 100;      // distinct pre-rendered frames (cycled while timing)
  double seconds = 2.0;  // time budget per measured method
  uint64_t seed = 1;
};

nlohmann::json RunDetectBenchmark(const DetectBenchmarkOptions& options);

}  // namespace ocelli
