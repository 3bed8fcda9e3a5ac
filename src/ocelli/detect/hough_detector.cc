#include "ocelli/detect/hough_detector.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>

#include "ocelli/detect/ellipse_fit.h"
#include "ocelli/util/check.h"

namespace ocelli {

namespace {

// Gradient magnitude at an integer pixel, grey levels per pixel (Sobel / 8).
inline float Mag(const cv::Mat& gx, const cv::Mat& gy, int x, int y) {
  const float a = gx.at<int16_t>(y, x), b = gy.at<int16_t>(y, x);
  return std::sqrt(a * a + b * b) * 0.125f;
}

inline float MagBilinear(const cv::Mat& gx, const cv::Mat& gy, float u, float v) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= gx.cols || y0 + 1 >= gx.rows) return 0;
  const float fx = u - x0, fy = v - y0;
  return (1 - fy) * ((1 - fx) * Mag(gx, gy, x0, y0) + fx * Mag(gx, gy, x0 + 1, y0)) +
         fy * ((1 - fx) * Mag(gx, gy, x0, y0 + 1) + fx * Mag(gx, gy, x0 + 1, y0 + 1));
}

inline void Splat(cv::Mat& acc, float u, float v, float w) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= acc.cols || y0 + 1 >= acc.rows) return;
  const float fx = u - x0, fy = v - y0;
  float* r0 = acc.ptr<float>(y0) + x0;
  float* r1 = acc.ptr<float>(y0 + 1) + x0;
  r0[0] += w * (1 - fx) * (1 - fy);
  r0[1] += w * fx * (1 - fy);
  r1[0] += w * (1 - fx) * fy;
  r1[1] += w * fx * fy;
}

}  // namespace

std::string HoughDetectorOptions::Validate() const {
  std::ostringstream os;
  if (!(min_radius_px >= 1 && max_radius_px > min_radius_px)) {
    os << "radius range [" << min_radius_px << ", " << max_radius_px << "]";
    return os.str();
  }
  if (!(radius_step_px > 0 && radius_step_px <= 2)) {
    os << "radius_step_px " << radius_step_px;
    return os.str();
  }
  if (!(gradient_threshold > 0)) {
    os << "gradient_threshold " << gradient_threshold;
    return os.str();
  }
  if (!(min_vote_fraction > 0)) {
    os << "min_vote_fraction " << min_vote_fraction;
    return os.str();
  }
  if (!(min_center_distance_px > 0)) {
    os << "min_center_distance_px " << min_center_distance_px;
    return os.str();
  }
  if (!(accumulator_sigma_px >= 0)) {
    os << "accumulator_sigma_px " << accumulator_sigma_px;
    return os.str();
  }
  if (!(min_support_fraction > 0 && min_support_fraction <= 1)) {
    os << "min_support_fraction " << min_support_fraction;
    return os.str();
  }
  if (!(support_band_px > 0)) {
    os << "support_band_px " << support_band_px;
    return os.str();
  }
  if (!(max_detections > 0)) {
    os << "max_detections " << max_detections;
    return os.str();
  }
  return "";
}

void HoughDetectorOptions::Check() const {
  const std::string e = Validate();
  OCELLI_CHECK_MSG(e.empty(), e);
}

HoughDetector::HoughDetector(const HoughDetectorOptions& options) : options_(options) {
  options_.Check();
}

void HoughDetector::Detect(const cv::Mat& image, std::vector<Detection>* detections) {
  OCELLI_CHECK_MSG(image.type() == CV_8UC1,
                   "HoughDetector wants CV_8UC1, got type " << image.type());
  OCELLI_CHECK(detections != nullptr);
  detections->clear();
  const int W = image.cols, H = image.rows;
  if (W < 3 || H < 3) return;
  // 1. Gradients and sub-pixel edge points.
  cv::Sobel(image, gx_, CV_16S, 1, 0, 3);
  cv::Sobel(image, gy_, CV_16S, 0, 1, 3);
  edges_.clear();
  const float thr8 = static_cast<float>(8.0 * options_.gradient_threshold);
  const float thr8_sq = thr8 * thr8;
  for (int y = 1; y < H - 1; ++y) {
    const int16_t* px = gx_.ptr<int16_t>(y);
    const int16_t* py = gy_.ptr<int16_t>(y);
    for (int x = 1; x < W - 1; ++x) {
      const float a = px[x], b = py[x];
      const float m2 = a * a + b * b;
      if (m2 <= thr8_sq) continue;
      // Non-maximum suppression along the gradient, quantised to the 8 neighbours.
      const float m = std::sqrt(m2);
      const float ux = a / m, uy = b / m;
      const int sx = static_cast<int>(std::lround(ux)), sy = static_cast<int>(std::lround(uy));
      const float m0 = m * 0.125f;
      const float mp = Mag(gx_, gy_, x + sx, y + sy), mm = Mag(gx_, gy_, x - sx, y - sy);
      if (!(m0 >= mp && m0 > mm)) continue;
      // Sub-pixel position across the edge: parabola through the magnitudes sampled
      // one pixel either side along the exact gradient direction.
      const float fp = MagBilinear(gx_, gy_, x + ux, y + uy);
      const float fm = MagBilinear(gx_, gy_, x - ux, y - uy);
      const float denom = fm - 2 * m0 + fp;
      float delta = denom < 0 ? 0.5f * (fm - fp) / denom : 0.0f;
      delta = std::clamp(delta, -0.5f, 0.5f);
      edges_.push_back({Eigen::Vector2f(x + delta * ux, y + delta * uy), Eigen::Vector2f(ux, uy)});
    }
  }
  // 2. Votes along the gradient over the radius range.
  acc_.create(H, W, CV_32F);
  acc_.setTo(0);
  const float r_min = static_cast<float>(options_.min_radius_px);
  const float r_max = static_cast<float>(options_.max_radius_px);
  const float r_step = static_cast<float>(options_.radius_step_px);
  // Each edge point spreads 1/r_step votes per pixel of radius; weight so that one edge
  // point contributes one vote per pixel travelled: a circle then gathers ~2 pi r.
  const float w = r_step;
  for (const EdgePoint& e : edges_) {
    for (float r = r_min; r <= r_max + 1e-4f; r += r_step) {
      Splat(acc_, e.p.x() + r * e.dir.x(), e.p.y() + r * e.dir.y(), w);
    }
  }
  // 3. Peaks.
  if (options_.accumulator_sigma_px > 0) {
    cv::GaussianBlur(acc_, acc_smooth_, cv::Size(0, 0), options_.accumulator_sigma_px);
  } else {
    acc_.copyTo(acc_smooth_);
  }
  // Gaussian smoothing spreads a point's votes: compare against the smoothed height of
  // a unit impulse.
  const double s = options_.accumulator_sigma_px;
  const float impulse_height =
      s > 0 ? static_cast<float>(1.0 / (2 * std::numbers::pi * s * s)) : 1.0f;
  const float min_votes = static_cast<float>(options_.min_vote_fraction * 2 * std::numbers::pi *
                                             options_.min_radius_px) *
                          impulse_height;
  peaks_.clear();
  for (int y = 1; y < H - 1; ++y) {
    const float* r0 = acc_smooth_.ptr<float>(y - 1);
    const float* r1 = acc_smooth_.ptr<float>(y);
    const float* r2 = acc_smooth_.ptr<float>(y + 1);
    for (int x = 1; x < W - 1; ++x) {
      const float v = r1[x];
      if (v < min_votes) continue;
      if (v < r1[x - 1] || v <= r1[x + 1] || v < r0[x - 1] || v < r0[x] || v < r0[x + 1] ||
          v <= r2[x - 1] || v <= r2[x] || v <= r2[x + 1]) {
        continue;
      }
      peaks_.push_back({x, y, v});
    }
  }
  std::sort(peaks_.begin(), peaks_.end(),
            [](const Peak& a, const Peak& b) { return a.votes > b.votes; });

  const int n_bins = static_cast<int>(std::ceil((r_max + 2.0f) / 0.5f)) + 1;
  radius_hist_.resize(n_bins);
  for (const Peak& pk : peaks_) {
    if (static_cast<int>(detections->size()) >= options_.max_detections) break;
    // Sub-pixel centre: a parabola through the peak along each axis.
    const float* r0 = acc_smooth_.ptr<float>(pk.y - 1);
    const float* r1 = acc_smooth_.ptr<float>(pk.y);
    const float* r2 = acc_smooth_.ptr<float>(pk.y + 1);
    const float dxd = r1[pk.x - 1] - 2 * r1[pk.x] + r1[pk.x + 1];
    const float dyd = r0[pk.x] - 2 * r1[pk.x] + r2[pk.x];
    const float ox =
        dxd < 0 ? std::clamp(0.5f * (r1[pk.x - 1] - r1[pk.x + 1]) / dxd, -0.5f, 0.5f) : 0;
    const float oy = dyd < 0 ? std::clamp(0.5f * (r0[pk.x] - r2[pk.x]) / dyd, -0.5f, 0.5f) : 0;
    Eigen::Vector2d c(pk.x + ox, pk.y + oy);
    bool suppressed = false;
    for (const Detection& d : *detections) {
      if ((d.uv_px - c).norm() < options_.min_center_distance_px) {
        suppressed = true;
        break;
      }
    }
    if (suppressed) continue;
    // 4. Radius: mode of the distances of the edge points facing the centre.
    std::fill(radius_hist_.begin(), radius_hist_.end(), 0.0f);
    near_.clear();
    const float reach = r_max + 2.0f;
    for (int i = 0; i < static_cast<int>(edges_.size()); ++i) {
      const EdgePoint& e = edges_[i];
      const float dx = static_cast<float>(c.x()) - e.p.x(),
                  dy = static_cast<float>(c.y()) - e.p.y();
      const float d2 = dx * dx + dy * dy;
      if (d2 > reach * reach || d2 < 0.25f) continue;
      const float d = std::sqrt(d2);
      if ((dx * e.dir.x() + dy * e.dir.y()) < 0.9f * d) continue;  // not facing the centre
      near_.push_back(i);
      const int bin = static_cast<int>(d / 0.5f);
      if (bin >= 0 && bin < n_bins) radius_hist_[bin] += 1.0f;
    }
    int best_bin = -1;
    float best = 0;
    for (int b = 1; b + 1 < n_bins; ++b) {
      const float v = radius_hist_[b - 1] + radius_hist_[b] + radius_hist_[b + 1];
      const float rb = (b + 0.5f) * 0.5f;
      if (rb < r_min - 0.5f || rb > r_max + 0.5f) continue;
      // Normalise by the circumference so a big circle's longer rim does not win
      // over the true, smaller one.
      const float score = v / rb;
      if (score > best) {
        best = score;
        best_bin = b;
      }
    }
    if (best_bin < 0) continue;
    double r = (best_bin + 0.5) * 0.5;
    // 5. Supporting edge points and the circle fit (twice: the band follows the fit).
    bool ok = false;
    Circle fit;
    for (int pass = 0; pass < 2; ++pass) {
      support_.clear();
      for (int i : near_) {
        const Eigen::Vector2d p = edges_[i].p.cast<double>();
        if (std::abs((p - c).norm() - r) < options_.support_band_px) support_.push_back(p);
      }
      if (static_cast<double>(support_.size()) <
          options_.min_support_fraction * 2 * std::numbers::pi * r) {
        ok = false;
        break;
      }
      const std::optional<Circle> f = FitCircle(support_);
      if (!f || (f->center - c).norm() > 2.0 || f->radius < r_min - 1 || f->radius > r_max + 1) {
        ok = false;
        break;
      }
      fit = *f;
      c = f->center;
      r = f->radius;
      ok = true;
    }
    if (!ok) continue;
    Detection det;
    det.uv_px = fit.center;
    det.radius_px = fit.radius;
    const double support = std::min(1.0, support_.size() / (2 * std::numbers::pi * fit.radius));
    det.score = support / (1.0 + fit.rms_residual);
    const double reach_px = fit.radius + 1.0;
    det.clipped = fit.center.x() - reach_px < -0.5 || fit.center.y() - reach_px < -0.5 ||
                  fit.center.x() + reach_px > W - 0.5 || fit.center.y() + reach_px > H - 0.5;
    detections->push_back(det);
  }
}

}  // namespace ocelli
