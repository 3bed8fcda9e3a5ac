// A rig: all cameras in one world frame, and its YAML file (readable by OpenCV's
// cv::FileStorage). Format, documented in docs/file-formats.md:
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
//
// When `parameters` is absent the model's parameters are taken from camera_matrix and
// distortion_coefficients (pinhole, opencv, zhang).
#pragma once

#include <string>
#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct Rig {
  std::vector<Camera> cameras;

  const Camera* Find(CameraId id) const;
  int IndexOf(CameraId id) const;  // -1 if absent
};

// Errors name the file, the camera and the key: "rig.yaml: camera 2: missing key
// 'camera_matrix'". Never throws.
Result<Rig> ReadRig(const std::string& path);
Status WriteRig(const std::string& path, const Rig& rig);

}  // namespace ocelli
