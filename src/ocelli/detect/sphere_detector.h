// The interface every sphere detector implements, so the frame-set helper, the pipeline
// and the `ocelli detect` command can run either detector (fast blob or the papers' CHT).
//
// A detector object holds its work buffers and reuses them frame after frame (no
// allocation per frame after the first frames); it is therefore not thread-safe: use
// one object per camera (frame_set_detector.h does that).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string_view>
#include <vector>

#include "ocelli/scene/detection.h"

namespace ocelli {

class SphereDetector {
 public:
  virtual ~SphereDetector() = default;

  // Detects bright spheres on a dark background in `image` (CV_8UC1, continuous or
  // not, as captured: never undistorted). Replaces the contents of *detections.
  // Centres are those of the imaged blob (see sphere_center.h for the perspective
  // correction). A wrong image type is a bug (OCELLI_CHECK), not an outcome: callers
  // that read files check the type first.
  virtual void Detect(const cv::Mat& image, std::vector<Detection>* detections) = 0;

  virtual std::string_view Name() const = 0;
};

}  // namespace ocelli
