// Detection over a folder of images as written by `ocelli sim` or `ocelli capture`:
// DIR/cam<k>/<frame>.png (8-bit grey), one sub-folder per camera, frame numbers in the
// file names. What `ocelli detect` runs; the command only parses flags.
//
// Output CSV (docs/file-formats.md): header `frame,camera,u_px,v_px,radius_px,score`, one
// row per detected sphere, rows ordered by frame then camera. u, v are pixels of the
// image as captured; with a rig and a sphere radius they are the projections of the
// sphere centres (sphere_center.h), otherwise the blob centres. Clipped and merged
// blobs are left out of the CSV (their centres are not sphere centres).
//
// Bad images (unreadable, not 8-bit grey, a size other than the camera's) are reported
// one line each, naming the file, and skipped: the run goes on.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/detect/blob_detector.h"
#include "ocelli/detect/frame_set_detector.h"
#include "ocelli/detect/hough_detector.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct FolderDetectionOptions {
  std::string in_dir;
  std::string out_csv;
  DetectMethod method = DetectMethod::kFast;
  BlobDetectorOptions blob;
  HoughDetectorOptions hough;
  // Optional: rig file (cameras by id = k of cam<k>) and sphere radius (mm) for the
  // sphere-centre correction; both or neither.
  std::string rig_path;
  double sphere_radius_mm = 0;
  // Threads for the cameras of a frame set (0 = min(cameras, cores)).
  int num_threads = 0;

  // "" if usable, else what is wrong.
  std::string Validate() const;
};

struct FolderDetectionSummary {
  int num_cameras = 0;
  int num_frames = 0;  // distinct frame numbers
  int images_read = 0;
  int images_failed = 0;   // unreadable / wrong type / wrong size
  int64_t detections = 0;  // rows written
  int64_t clipped = 0;     // left out: touching the border
  int64_t merged = 0;      // left out: touching spheres
  int64_t corrected = 0;   // centres moved by the sphere-centre correction
  double seconds = 0;
  std::vector<std::string> errors;  // one line per failed image, naming the file
};

// Fails (InvalidArgument / NotFound / IoError) only when the run cannot start or the
// output cannot be written; bad images are counted in the summary.
Result<FolderDetectionSummary> DetectFolder(const FolderDetectionOptions& options);

}  // namespace ocelli
