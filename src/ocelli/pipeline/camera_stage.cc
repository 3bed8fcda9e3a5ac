#include "ocelli/pipeline/camera_stage.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "ocelli/detect/frame_set_detector.h"
#include "ocelli/detect/sphere_center.h"
#include "ocelli/track/tracker2d.h"
#include "ocelli/util/check.h"

namespace ocelli {

std::string CameraStageOptions::Validate() const {
  DetectMethod m;
  if (!DetectMethodFromName(detector, &m)) return "detector must be 'fast' or 'hough'";
  if (!(sphere_radius_mm >= 0) || !std::isfinite(sphere_radius_mm))
    return "sphere_radius_mm must be a number >= 0";
  if (!(min_radius_px > 0) || !(max_radius_px > min_radius_px) || !std::isfinite(max_radius_px)) {
    return "need 0 < min_radius_px < max_radius_px";
  }
  if (std::string e = tracker.Validate(); !e.empty()) return "tracker: " + e;
  // The detectors' own options (a fixed threshold from a flag or the network) with the
  // radius range they will get, named here so that no value reaches their internal checks.
  BlobDetectorOptions b = blob;
  HoughDetectorOptions h = hough;
  b.min_radius_px = h.min_radius_px = min_radius_px;
  b.max_radius_px = h.max_radius_px = max_radius_px;
  if (std::string e = b.Validate(); !e.empty()) return "blob detector: " + e;
  if (std::string e = h.Validate(); !e.empty()) return "hough detector: " + e;
  return "";
}

struct CameraStage::Impl {
  Camera camera;
  CameraStageOptions options;
  std::unique_ptr<SphereDetector> detector;
  Tracker2d tracker;
  // The sphere-centre correction tabulated for this camera (it does not depend on the
  // sphere's size in mm, only on the blob's in pixels).
  SphereCenterTable sphere_centers;
  std::vector<Detection> detections;  // reused
  std::vector<Detection> kept;        // reused
  std::vector<char> crowded;          // reused, per detection
  std::vector<int> order;             // reused

  Impl(const Camera& cam, const CameraStageOptions& opts)
      : camera(cam), options(opts), tracker(opts.tracker), sphere_centers(cam) {
    MakeDetector(opts);
  }

  void MakeDetector(const CameraStageOptions& opts) {
    DetectMethod method = DetectMethod::kFast;
    DetectMethodFromName(opts.detector, &method);
    BlobDetectorOptions blob = opts.blob;
    blob.min_radius_px = opts.min_radius_px;
    blob.max_radius_px = opts.max_radius_px;
    HoughDetectorOptions hough = opts.hough;
    hough.min_radius_px = opts.min_radius_px;
    hough.max_radius_px = opts.max_radius_px;
    detector = MakeSphereDetector(method, blob, hough);
  }

  // crowded[i]: detection i's centre window reaches another detection's disc (a sweep
  // over the detections sorted by u).
  void MarkCrowded(const std::vector<Detection>& dets) {
    crowded.assign(dets.size(), 0);
    if (!options.drop_crowded || dets.size() < 2) return;
    order.resize(dets.size());
    double max_radius = 0;
    for (size_t i = 0; i < dets.size(); ++i) {
      order[i] = static_cast<int>(i);
      max_radius = std::max(max_radius, dets[i].radius_px);
    }
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return dets[a].uv_px.x() < dets[b].uv_px.x(); });
    const double margin = options.blob.window_margin_px;
    for (size_t a = 0; a < order.size(); ++a) {
      const Detection& p = dets[order[a]];
      for (size_t b = a + 1; b < order.size(); ++b) {
        const Detection& q = dets[order[b]];
        if (q.uv_px.x() - p.uv_px.x() > 2 * max_radius + margin) break;
        const double d = (q.uv_px - p.uv_px).norm();
        if (d < p.radius_px + margin + q.radius_px) crowded[order[a]] = crowded[order[b]] = 1;
      }
    }
  }

  CameraObservations Track(const std::vector<Detection>& dets, int64_t sequence, double time_s,
                           int64_t timestamp_ns) {
    // Clipped blobs have biased centres and merged blobs are several spheres: neither
    // is a measurement of one sphere centre, so neither reaches the 3-D stage.
    MarkCrowded(dets);
    kept.clear();
    for (size_t i = 0; i < dets.size(); ++i) {
      const Detection& d = dets[i];
      if (!d.clipped && !d.merged && !crowded[i]) kept.push_back(d);
    }
    if (options.sphere_radius_mm > 0) {
      CorrectSphereCenters(&sphere_centers, &kept);
    }
    CameraObservations out;
    out.camera_id = camera.camera_id;
    out.sequence = sequence;
    out.timestamp_ns = timestamp_ns;
    out.observations = tracker.Update(kept, time_s);
    return out;
  }
};

CameraStage::CameraStage(const Camera& camera, const CameraStageOptions& options) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "CameraStageOptions: " << e);
  impl_ = std::make_unique<Impl>(camera, options);
}
CameraStage::~CameraStage() = default;
CameraStage::CameraStage(CameraStage&&) noexcept = default;
CameraStage& CameraStage::operator=(CameraStage&&) noexcept = default;

CameraObservations CameraStage::Process(const cv::Mat& image, int64_t sequence, double time_s,
                                        int64_t timestamp_ns) {
  OCELLI_CHECK_MSG(image.type() == CV_8UC1 && image.cols == impl_->camera.width &&
                       image.rows == impl_->camera.height,
                   "camera " << impl_->camera.camera_id << ": image must be 8-bit grey "
                             << impl_->camera.width << "x" << impl_->camera.height);
  impl_->detector->Detect(image, &impl_->detections);
  return impl_->Track(impl_->detections, sequence, time_s, timestamp_ns);
}

CameraObservations CameraStage::ProcessDetections(const std::vector<Detection>& detections,
                                                  int64_t sequence, double time_s,
                                                  int64_t timestamp_ns) {
  return impl_->Track(detections, sequence, time_s, timestamp_ns);
}

const Camera& CameraStage::camera() const { return impl_->camera; }

const CameraStageOptions& CameraStage::options() const { return impl_->options; }

std::string CameraStage::SetDetection(const CameraStageOptions& options) {
  CameraStageOptions next = options;
  next.tracker = impl_->options.tracker;
  if (std::string e = next.Validate(); !e.empty()) return e;
  try {
    impl_->MakeDetector(next);  // the old detector stays if the new options are refused
  } catch (const std::exception& e) {
    return e.what();
  }
  impl_->options = next;
  return "";
}

std::string CameraStage::SetOptions(const CameraStageOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) return e;
  try {
    impl_->MakeDetector(options);  // the old detector stays if the new options are refused
  } catch (const std::exception& e) {
    return e.what();
  }
  // New 2-D tracking options need new 2-D tracks; the same ones keep them.
  if (!(options.tracker == impl_->options.tracker)) impl_->tracker = Tracker2d(options.tracker);
  impl_->options = options;
  return "";
}

}  // namespace ocelli
