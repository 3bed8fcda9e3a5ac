// The camera-side stage of the tracker (Bamrungthai & Sangveraphunsiri, "2-D tracking module"): one
// per camera, image -> detected sphere centres -> 2-D identification and tracking -> observations.
// A camera node runs it next to its cameras; the single-process tracker runs it in-line.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/hough_detector.h"
#include "ocelli/scene/detection.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/track/tracker2d.h"

namespace ocelli {

struct CameraStageOptions {
  // "fast" (threshold + components + sub-pixel fit) or "hough" (the papers' CHT).
  std::string detector = "fast";
  // Radius of the spheres for the sphere-centre correction (perspective bias), mm;
  // 0 disables the correction.
  double sphere_radius_mm = 10.0;
  // Largest and smallest imaged radius to accept, px. 1 px: a studio's far markers are
  // 1.5-2 px in radius (14 mm at 4-5 m) and still centred to a few hundredths of a pixel;
  // a larger floor throws their views away. The coarse scan then reads every row.
  double min_radius_px = 1.0;
  double max_radius_px = 40.0;
  // A blob whose centre window (its radius + blob.window_margin_px) reaches another blob's
  // disc has part of that blob's light in its centroid: a centre biased by tenths of a
  // pixel that passes every gate (two markers side by side in a view). Such blobs are
  // kept out of the 3-D stage like merged ones; the other cameras carry the marker.
  bool drop_crowded = true;
  // The detectors' own options (their radius ranges are overwritten by the two above).
  BlobDetectorOptions blob;
  HoughDetectorOptions hough;
  // 2-D identification and tracking (the papers' best-first search or the exact one).
  Tracker2dOptions tracker;
  std::string Validate() const;
  bool operator==(const CameraStageOptions&) const = default;
};

class CameraStage {
 public:
  CameraStage(const Camera& camera, const CameraStageOptions& options);
  ~CameraStage();
  CameraStage(CameraStage&&) noexcept;
  CameraStage& operator=(CameraStage&&) noexcept;

  // Detects and tracks in one image (8-bit grey, the camera's size).
  CameraObservations Process(const cv::Mat& image, int64_t sequence, double time_s,
                             int64_t timestamp_ns);
  // Tracks detections made elsewhere (the `detections:FILE.csv` source).
  CameraObservations ProcessDetections(const std::vector<Detection>& detections, int64_t sequence,
                                       double time_s, int64_t timestamp_ns);

  const Camera& camera() const;
  const CameraStageOptions& options() const;
  // New detector, radius range and sphere radius between frames (a control app's
  // parameters); the 2-D tracks go on. `options.tracker` is not changed.
  // Empty string if applied, else why not (the stage keeps its options).
  std::string SetDetection(const CameraStageOptions& options);
  // Every option, the 2-D tracking ones too: with other 2-D tracking options the 2-D
  // tracks start again. Refused as a whole (the message; the old options stay) or "".
  std::string SetOptions(const CameraStageOptions& options);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ocelli
