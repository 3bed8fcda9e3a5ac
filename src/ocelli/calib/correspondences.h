// Point correspondences for calibration: world (or board) points and the pixels where
// they were seen, one group per view (image). Readers for the correspondences CSV of
// docs/file-formats.md and for the two reference datasets (Zhang's Model.txt + dataN.txt, Willson's
// *_cd.dat), so they can be calibrated directly or converted to CSV.
//
// Correspondences CSV (docs/file-formats.md): header `view,x,y,z,u,v`, one row per point; `view` an
// integer (rows of one view need not be contiguous; views are returned in increasing
// order), x y z the world point (mm, or any consistent unit), u v the pixel (distorted
// image, origin at the centre of the top-left pixel).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct ViewCorrespondences {
  int view = 0;                         // the id in the file (or the image index)
  std::string name;                     // image file name or "view <id>", for reports
  std::vector<Eigen::Vector3d> points;  // in the world / board frame
  std::vector<Eigen::Vector2d> pixels;  // same size as points
};

// Errors name the file and line: "c.csv:12: expected 6 fields, got 5".
Result<std::vector<ViewCorrespondences>> ReadCorrespondencesCsv(const std::string& path);
Status WriteCorrespondencesCsv(const std::string& path,
                               const std::vector<ViewCorrespondences>& views);

// Zhang's example (zhang-1998 dataset): `model_path` (Model.txt, 64 lines of 4 (x, y)
// corners of one square, inches) and the data files (same layout, pixels). Points get
// z = 0; one view per data file, named after it.
Result<std::vector<ViewCorrespondences>> ReadZhangData(const std::string& model_path,
                                                       const std::vector<std::string>& data_paths);

// Willson's calibration data (`xw yw zw Xf Yf` per line, mm and frame-buffer pixels):
// one view.
Result<ViewCorrespondences> ReadWillsonCd(const std::string& path);

}  // namespace ocelli
