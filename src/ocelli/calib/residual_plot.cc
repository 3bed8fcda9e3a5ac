#include "ocelli/calib/residual_plot.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "ocelli/util/check.h"

namespace ocelli {

cv::Mat DrawResidualPlot(int width, int height, const std::vector<ViewCorrespondences>& views,
                         const std::vector<ViewResidual>& residuals, double magnification) {
  OCELLI_CHECK_EQ(views.size(), residuals.size());
  OCELLI_CHECK(width > 0 && height > 0);
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  double worst = 0;
  for (const ViewResidual& r : residuals)
    for (const Eigen::Vector2d& d : r.residuals_px) worst = std::max(worst, d.norm());
  if (magnification <= 0) magnification = worst > 0 ? 40.0 / worst : 1.0;
  for (size_t i = 0; i < views.size(); ++i) {
    // Distinct hues per view.
    cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(static_cast<int>((i * 47) % 180), 220, 200)), bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    const cv::Scalar colour(c[0], c[1], c[2]);
    OCELLI_CHECK_EQ(views[i].pixels.size(), residuals[i].residuals_px.size());
    for (size_t k = 0; k < views[i].pixels.size(); ++k) {
      const Eigen::Vector2d p = views[i].pixels[k];
      const Eigen::Vector2d q = p + magnification * residuals[i].residuals_px[k];
      // Sub-pixel drawing: 4 fractional bits.
      const cv::Point pp(static_cast<int>(p.x() * 16), static_cast<int>(p.y() * 16));
      const cv::Point qq(static_cast<int>(q.x() * 16), static_cast<int>(q.y() * 16));
      cv::circle(img, pp, 2 * 16, colour, 1, cv::LINE_AA, 4);
      cv::line(img, pp, qq, colour, 1, cv::LINE_AA, 4);
    }
  }
  char text[160];
  std::snprintf(text, sizeof(text), "residuals x%.0f (max %.3f px, rms %.3f px)", magnification,
                worst, OverallRms(residuals));
  cv::putText(img, text, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return img;
}

}  // namespace ocelli
