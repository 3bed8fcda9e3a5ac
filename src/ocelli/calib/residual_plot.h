// A picture of the calibration residuals for people who would rather look: every point
// at its observed pixel, a line along its residual (projected - observed) magnified so
// the largest is about 40 px, one colour per view, the scale written in the corner.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "ocelli/calib/calibration_result.h"
#include "ocelli/calib/correspondences.h"

namespace ocelli {

// BGR image of width x height. `magnification` <= 0: automatic (largest residual ->
// 40 px). views[i] and residuals[i] describe the same view.
cv::Mat DrawResidualPlot(int width, int height, const std::vector<ViewCorrespondences>& views,
                         const std::vector<ViewResidual>& residuals, double magnification = 0);

}  // namespace ocelli
