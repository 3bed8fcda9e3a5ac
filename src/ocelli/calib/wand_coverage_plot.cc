#include "ocelli/calib/wand_coverage_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace ocelli {

namespace {

const cv::Scalar kBlack(0, 0, 0), kEmpty(235, 235, 235);
const cv::Scalar kCamera(40, 40, 220);  // red
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Colour of t in [0, 1] on OpenCV's viridis map.
cv::Scalar Viridis(double t) {
  cv::Mat g(1, 1, CV_8UC1, cv::Scalar(std::clamp(static_cast<int>(std::lround(255 * t)), 0, 255)));
  cv::Mat c;
  cv::applyColorMap(g, c, cv::COLORMAP_VIRIDIS);
  const cv::Vec3b v = c.at<cv::Vec3b>(0, 0);
  return cv::Scalar(v[0], v[1], v[2]);
}

void Text(cv::Mat* img, const std::string& s, cv::Point p, double size = 0.45,
          bool centred = false) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, size, 1, &base);
  if (centred) p.x -= sz.width / 2;
  cv::putText(*img, s, p, kFont, size, kBlack, 1, cv::LINE_AA);
}

std::string Metres(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%g", std::round(v * 10) / 10);
  return b;
}

// A grid of the plane (u, v) in metres of the levelled frame.
struct Grid {
  double u0 = 0, v0 = 0, cell = 0.1;
  int cols = 1, rows = 1;
  std::vector<double> samples, cameras;  // per cell: markers, sum of their cameras
  void Add(double u, double v, int n_cameras) {
    const int c = static_cast<int>(std::floor((u - u0) / cell));
    const int r = static_cast<int>(std::floor((v - v0) / cell));
    if (c < 0 || r < 0 || c >= cols || r >= rows) return;
    samples[r * cols + c] += 1;
    cameras[r * cols + c] += n_cameras;
  }
};

// One panel: the plot area at (x0, y0) of w x h px, `scale` px per metre.
struct Panel {
  int x0 = 0, y0 = 0, w = 0, h = 0;
  double u_min = 0, v_min = 0, scale = 1;
  cv::Point At(double u, double v) const {
    return cv::Point(static_cast<int>(std::lround(x0 + (u - u_min) * scale)),
                     static_cast<int>(std::lround(y0 + h - (v - v_min) * scale)));
  }
};

void DrawAxes(cv::Mat* img, const Panel& p, const std::string& u_name, const std::string& v_name,
              const std::string& title) {
  cv::rectangle(*img, cv::Rect(p.x0, p.y0, p.w, p.h), kBlack, 1);
  const double u_max = p.u_min + p.w / p.scale, v_max = p.v_min + p.h / p.scale;
  const double step = (u_max - p.u_min) > 8 || (v_max - p.v_min) > 8 ? 2.0 : 1.0;
  for (double u = std::ceil(p.u_min / step) * step; u <= u_max; u += step) {
    const cv::Point a = p.At(u, p.v_min);
    cv::line(*img, a, a + cv::Point(0, 5), kBlack, 1);
    Text(img, Metres(u), a + cv::Point(0, 20), 0.4, true);
  }
  for (double v = std::ceil(p.v_min / step) * step; v <= v_max; v += step) {
    const cv::Point a = p.At(p.u_min, v);
    cv::line(*img, a, a - cv::Point(5, 0), kBlack, 1);
    Text(img, Metres(v), a + cv::Point(-40, 5), 0.4);
  }
  Text(img, u_name, cv::Point(p.x0 + p.w / 2, p.y0 + p.h + 38), 0.45, true);
  Text(img, v_name, cv::Point(p.x0 - 55, p.y0 - 8), 0.45);
  Text(img, title, cv::Point(p.x0 + p.w / 2, p.y0 - 8), 0.5, true);
}

// A vertical colour bar right of the panel: `labels` at fractions of its height.
void DrawColourBar(cv::Mat* img, const Panel& p, const std::string& title,
                   const std::vector<std::pair<double, std::string>>& labels) {
  const int x = p.x0 + p.w + 15, w = 16, y0 = p.y0 + 20, h = p.h - 40;
  for (int k = 0; k < h; ++k) {
    cv::line(*img, cv::Point(x, y0 + h - k), cv::Point(x + w, y0 + h - k),
             Viridis(static_cast<double>(k) / (h - 1)), 1);
  }
  cv::rectangle(*img, cv::Rect(x, y0, w, h), kBlack, 1);
  for (const auto& [t, s] : labels) {
    const int y = y0 + h - static_cast<int>(std::lround(t * h));
    cv::line(*img, cv::Point(x + w, y), cv::Point(x + w + 4, y), kBlack, 1);
    Text(img, s, cv::Point(x + w + 7, y + 5), 0.4);
  }
  Text(img, title, cv::Point(x - 4, y0 - 8), 0.4);
}

}  // namespace

Rigid3d LevelledViewFrame(const WandCalibrationResult& result) {
  const Rig& rig = result.rig;
  Eigen::Vector3d look = Eigen::Vector3d::Zero();
  for (const Camera& c : rig.cameras)
    look += c.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  const Camera& root = rig.cameras.at(result.root_camera);
  const Eigen::Quaterniond world_from_root = root.cam_from_world.rotation.conjugate();
  // Cameras facing each other across the room (or one camera) look level on average: up
  // is then the root camera's image up.
  Eigen::Vector3d up = look.norm() > 0.3 * rig.cameras.size()
                           ? Eigen::Vector3d(-look.normalized())
                           : Eigen::Vector3d(world_from_root * -Eigen::Vector3d::UnitY());
  Eigen::Vector3d x = world_from_root * Eigen::Vector3d::UnitX();
  x -= x.dot(up) * up;
  if (x.norm() < 1e-6) x = up.unitOrthogonal();
  x.normalize();
  Eigen::Matrix3d view_from_world_R;
  view_from_world_R.row(0) = x.transpose();
  view_from_world_R.row(1) = up.cross(x).transpose();
  view_from_world_R.row(2) = up.transpose();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& [frame, markers] : result.markers_in_world) {
    for (const Eigen::Vector3d& m : markers) {
      mean += m;
      ++n;
    }
  }
  if (n > 0) mean /= n;
  return Rigid3d(view_from_world_R, -(view_from_world_R * mean));
}

cv::Mat DrawWandCoverage(const WandCalibrationResult& result, const WandCoverageOptions& options) {
  const Rigid3d view =
      options.view_from_world ? *options.view_from_world : LevelledViewFrame(result);
  // Everything in metres of the view frame.
  struct Sample {
    Eigen::Vector3d p;
    int cameras;
  };
  std::vector<Sample> samples;
  for (const auto& [frame, markers] : result.markers_in_world) {
    auto n = result.cameras_in_frame.find(frame);
    const int nc = n == result.cameras_in_frame.end() ? 0 : n->second;
    for (const Eigen::Vector3d& m : markers) samples.push_back({view * m / 1000, nc});
  }
  std::vector<Eigen::Vector3d> centres, axes;
  for (const Camera& c : result.rig.cameras) {
    centres.push_back(view * c.CenterInWorld() / 1000);
    axes.push_back(view.rotation *
                   (c.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ()));
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const Sample& s : samples) lo = lo.cwiseMin(s.p), hi = hi.cwiseMax(s.p);
  for (const Eigen::Vector3d& c : centres) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  if (!(lo.x() <= hi.x())) lo = hi = Eigen::Vector3d::Zero();
  const double margin = 0.3;
  lo -= Eigen::Vector3d::Constant(margin);
  hi += Eigen::Vector3d::Constant(margin);
  const double cell = options.cell_m;
  auto make_grid = [&](int a, int b) {
    Grid g;
    g.cell = cell;
    g.u0 = std::floor(lo(a) / cell) * cell;
    g.v0 = std::floor(lo(b) / cell) * cell;
    g.cols = std::max(1, static_cast<int>(std::ceil((hi(a) - g.u0) / cell)));
    g.rows = std::max(1, static_cast<int>(std::ceil((hi(b) - g.v0) / cell)));
    g.samples.assign(g.cols * g.rows, 0);
    g.cameras.assign(g.cols * g.rows, 0);
    for (const Sample& s : samples) g.Add(s.p(a), s.p(b), s.cameras);
    return g;
  };
  const Grid top = make_grid(0, 1), side = make_grid(0, 2);
  double most = 1;
  for (double n : top.samples) most = std::max(most, n);
  for (double n : side.samples) most = std::max(most, n);
  int max_cameras = 2;
  for (const Sample& s : samples) max_cameras = std::max(max_cameras, s.cameras);
  max_cameras = std::max(max_cameras, static_cast<int>(result.rig.cameras.size()));

  // One scale for both views so their sizes compare.
  const int plot_w = 520, plot_h_max = 420;
  const double extent_u = top.cols * cell, extent_top = top.rows * cell,
               extent_side = side.rows * cell;
  const double scale = std::min(plot_w / extent_u, plot_h_max / std::max(extent_top, extent_side));
  const int w = static_cast<int>(std::lround(extent_u * scale));
  const int h_top = static_cast<int>(std::lround(extent_top * scale));
  const int h_side = static_cast<int>(std::lround(extent_side * scale));
  const int left = 70, right = 110, title_h = 60, row_gap = 80;
  const int panel_w = left + w + right;
  const int row_h = std::max(h_top, h_side) + row_gap;
  cv::Mat img(title_h + 2 * row_h, 2 * panel_w, CV_8UC3, cv::Scalar(255, 255, 255));

  char line[200];
  std::snprintf(line, sizeof(line),
                "wand coverage: %zu frames, %zu marker samples, cell %.0f mm; cameras in red "
                "(id, viewing direction)",
                result.markers_in_world.size(), samples.size(), cell * 1000);
  Text(&img, line, cv::Point(15, 22), 0.5);
  Text(&img,
       "levelled frame: z up (against the cameras' mean view), x along camera " +
           std::to_string(result.rig.cameras.at(result.root_camera).camera_id.value) +
           "'s x, origin at the samples' mean; metres",
       cv::Point(15, 42), 0.45);

  const double log_most = std::log10(most + 1);
  auto sample_colour = [&](double n) { return Viridis(std::log10(n + 1) / log_most); };
  auto camera_colour = [&](double mean) {
    return Viridis(std::clamp((mean - 2) / std::max(1, max_cameras - 2), 0.0, 1.0));
  };
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 2; ++col) {
      const Grid& g = col == 0 ? top : side;
      Panel p;
      p.x0 = col * panel_w + left;
      p.y0 = title_h + row * row_h + 30;
      p.w = w;
      p.h = col == 0 ? h_top : h_side;
      p.u_min = g.u0;
      p.v_min = g.v0;
      p.scale = scale;
      cv::rectangle(img, cv::Rect(p.x0, p.y0, p.w, p.h), kEmpty, cv::FILLED);
      for (int r = 0; r < g.rows; ++r) {
        for (int c = 0; c < g.cols; ++c) {
          const double n = g.samples[r * g.cols + c];
          if (n == 0) continue;
          const cv::Scalar colour =
              row == 0 ? sample_colour(n) : camera_colour(g.cameras[r * g.cols + c] / n);
          cv::rectangle(img,
                        cv::Rect(p.At(g.u0 + c * cell, g.v0 + (r + 1) * cell),
                                 p.At(g.u0 + (c + 1) * cell, g.v0 + r * cell)),
                        colour, cv::FILLED);
        }
      }
      const int b = col == 0 ? 1 : 2;  // the view's vertical axis
      // Cameras one behind the other in a view share one label ("1,7").
      std::vector<std::pair<cv::Point, std::string>> labels;
      for (size_t k = 0; k < centres.size(); ++k) {
        const cv::Point c = p.At(centres[k](0), centres[k](b));
        const Eigen::Vector2d d(axes[k](0), axes[k](b));
        const cv::Point tip = p.At(centres[k](0) + 0.4 * d.x(), centres[k](b) + 0.4 * d.y());
        cv::line(img, c, tip, kCamera, 2, cv::LINE_AA);
        cv::circle(img, c, 5, kCamera, cv::FILLED, cv::LINE_AA);
        const std::string id = std::to_string(result.rig.cameras[k].camera_id.value);
        auto near = std::find_if(labels.begin(), labels.end(),
                                 [&](const auto& l) { return cv::norm(l.first - c) < 14; });
        if (near == labels.end()) {
          labels.push_back({c, id});
        } else {
          near->second += "," + id;
        }
      }
      for (const auto& [c, id] : labels) Text(&img, id, c + cv::Point(7, -6), 0.45);
      DrawAxes(&img, p, "x (m)", col == 0 ? "y (m)" : "z (m)",
               std::string(col == 0 ? "top view" : "side view") + ": " +
                   (row == 0 ? "wand markers per cell" : "cameras per marker (mean)"));
      if (row == 0) {
        std::vector<std::pair<double, std::string>> labels;
        double last = 1;
        for (double n = 1; n <= most; n *= 10) {
          labels.push_back({std::log10(n + 1) / log_most, std::to_string(static_cast<int>(n))});
          last = n;
        }
        if (most > 2 * last) labels.push_back({1.0, std::to_string(static_cast<int>(most))});
        DrawColourBar(&img, p, "markers", labels);
      } else {
        std::vector<std::pair<double, std::string>> labels;
        for (int n = 2; n <= max_cameras; ++n) {
          labels.push_back(
              {static_cast<double>(n - 2) / std::max(1, max_cameras - 2), std::to_string(n)});
        }
        DrawColourBar(&img, p, "cameras", labels);
      }
    }
  }
  return img;
}

}  // namespace ocelli
