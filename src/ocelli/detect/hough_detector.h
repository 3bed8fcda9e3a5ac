// The papers' detector: the circular Hough transform (CHT) for centre and radius
// (Uttamang & Sangveraphunsiri, "feature extraction": "The circular Hough transform
// has been employed to detect center point and radius of the object"), in its
// gradient-voting form (Kimme, Ballard & Sklansky 1975): each edge pixel votes only
// along its gradient direction, over the radius range, so the accumulator is 2-D
// (centres) instead of 3-D (centres x radii).
//
// Steps per frame:
//   1. Sobel gradients (cv::Sobel); edge points are gradient-magnitude maxima along the
//      gradient (non-maximum suppression as in Canny), above gradient_threshold, each
//      moved to its sub-pixel position by a parabola through the magnitudes across
//      the edge;
//   2. voting: each edge point adds bilinear-splatted votes at p + r * g/|g| for r in
//      [min_radius, max_radius] (bright spheres on a dark background: the gradient
//      points inward, so one direction only);
//   3. peaks of the (Gaussian-smoothed) accumulator above min_votes, at least
//      min_center_distance apart; sub-pixel centre by a parabola through the peak;
//   4. radius: the mode of the distance histogram of the edge points facing the centre;
//   5. refinement: a geometric least-squares circle fit (ellipse_fit.h) on the edge
//      points that support (centre, radius) — the sub-pixel centre and radius reported.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "ocelli/detect/sphere_detector.h"
#include "ocelli/scene/detection.h"

namespace ocelli {

struct HoughDetectorOptions {
  // Searched radius range, pixels, and the step of the votes along a gradient ray.
  double min_radius_px = 3.0;
  double max_radius_px = 40.0;
  double radius_step_px = 0.5;
  // Edge points: Sobel gradient magnitude (grey levels per pixel) above this.
  double gradient_threshold = 12.0;
  // A centre needs at least min_vote_fraction * 2 pi r_min votes (each edge point of a
  // full circle gives about one vote at its centre).
  double min_vote_fraction = 0.5;
  // Peaks closer than this are one circle (the stronger kept).
  double min_center_distance_px = 3.0;
  // Sigma of the Gaussian smoothing of the accumulator, pixels.
  double accumulator_sigma_px = 1.0;
  // A circle is kept if at least this fraction of its circumference has supporting
  // edge points (rejects arcs and noise).
  double min_support_fraction = 0.5;
  // Edge points within this distance of the circle support it (pixels).
  double support_band_px = 1.5;
  int max_detections = 512;

  std::string Validate() const;  // the first value out of range, named; empty: all good
  void Check() const;            // throws CheckError with Validate's message
  bool operator==(const HoughDetectorOptions&) const = default;
};

class HoughDetector final : public SphereDetector {
 public:
  explicit HoughDetector(const HoughDetectorOptions& options = {});

  void Detect(const cv::Mat& image, std::vector<Detection>* detections) override;
  std::string_view Name() const override { return "hough"; }
  const HoughDetectorOptions& options() const { return options_; }

 private:
  struct EdgePoint {
    Eigen::Vector2f p;    // sub-pixel position
    Eigen::Vector2f dir;  // unit gradient (towards brighter)
  };
  struct Peak {
    int x, y;
    float votes;
  };

  HoughDetectorOptions options_;
  cv::Mat gx_, gy_, acc_, acc_smooth_;
  std::vector<EdgePoint> edges_;
  std::vector<Peak> peaks_;
  std::vector<float> radius_hist_;
  std::vector<Eigen::Vector2d> support_;
  std::vector<int> near_;
};

}  // namespace ocelli
