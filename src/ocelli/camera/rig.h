// A rig: all cameras in one world frame, and its YAML file (written with OpenCV's
// cv::FileStorage, which reads it back; ocelli reads it with yaml-cpp, whose parser ends
// on every input). Format, documented in docs/file-formats.md:
//
//   %YAML:1.0
//   ---
//   cameras:
//     - id: 0
//       model: opencv                    # pinhole | zhang | zhang_inverse | opencv | tsai
//       image_width: 640
//       image_height: 480
//       camera_matrix: !!opencv-matrix  {rows: 3, cols: 3, dt: d, data: [...]}
//       distortion_coefficients: !!opencv-matrix {rows: 1, cols: 5, ...}  # OpenCV order,
//                                        # only where the model has an OpenCV equivalent
//       cam_from_world: !!opencv-matrix {rows: 4, cols: 4, ...}            # mm
//       parameters: {fx: ..., fy: ..., ...}  # the model's own parameters, by name;
//                                           # authoritative when present
//   world_frame: "..."                   # optional: how the world frame was set (e.g.
//                                        # "floor L-frame, 4 markers, rms 0.03 mm")
//
// When `parameters` is absent the model's parameters are taken from camera_matrix and
// distortion_coefficients (pinhole, opencv, zhang); zhang_inverse and tsai need it.
// Parameter names per model: CameraModelParamNames (camera_models.h), e.g. opencv
// fx fy cx cy k1 k2 p1 p2 k3, zhang alpha beta gamma u0 v0 k1 k2, tsai f_mm kappa1 cx cy
// sx dx_mm dy_mm ncx nfx. cam_from_world's 3x3 part must be a rotation (to 1e-6).
// WriteRig validates every camera before it opens the file (no half-written files).
#pragma once

#include <string>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct Rig {
  std::vector<Camera> cameras;
  // How the world frame was set (`ocelli calibrate world`, or the calibration that made
  // the rig); empty when unknown. Written as the top-level key `world_frame`.
  std::string world_frame;

  const Camera* Find(CameraId id) const;
  int IndexOf(CameraId id) const;  // -1 if absent
};

// Errors name the file, the camera and the key: "rig.yaml: camera 2: missing key
// 'camera_matrix'". Never throws.
Result<Rig> ReadRig(const std::string& path);
Status WriteRig(const std::string& path, const Rig& rig);

}  // namespace ocelli
