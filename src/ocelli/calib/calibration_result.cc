#include "ocelli/calib/calibration_result.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "ocelli/util/check.h"

namespace ocelli {

std::vector<ViewResidual> ComputeViewResiduals(const Camera& camera,
                                               const std::vector<Rigid3d>& cam_from_board,
                                               const std::vector<ViewCorrespondences>& views) {
  OCELLI_CHECK_EQ(cam_from_board.size(), views.size());
  std::vector<ViewResidual> out;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewResidual r;
    r.name = views[i].name;
    r.num_points = static_cast<int>(views[i].points.size());
    double sse = 0;
    for (size_t k = 0; k < views[i].points.size(); ++k) {
      const Eigen::Vector2d uv = camera.ImgFromCam(cam_from_board[i] * views[i].points[k]);
      const Eigen::Vector2d d = uv - views[i].pixels[k];
      r.residuals_px.push_back(d);
      sse += d.squaredNorm();
      r.mean_px += d.norm();
      r.max_px = std::max(r.max_px, d.norm());
    }
    r.rms_px = r.num_points > 0 ? std::sqrt(sse / r.num_points) : 0.0;
    if (r.num_points > 0) r.mean_px /= r.num_points;
    out.push_back(std::move(r));
  }
  return out;
}

double OverallRms(const std::vector<ViewResidual>& views) {
  double sse = 0;
  int n = 0;
  for (const ViewResidual& v : views) {
    for (const Eigen::Vector2d& d : v.residuals_px) sse += d.squaredNorm();
    n += v.num_points;
  }
  return n > 0 ? std::sqrt(sse / n) : 0.0;
}

nlohmann::json CalibrationJson(const CalibrationResult& result) {
  nlohmann::json j;
  j["method"] = result.method;
  j["model"] = std::string(CameraModelName(result.camera.model_id));
  j["image_width"] = result.camera.width;
  j["image_height"] = result.camera.height;
  j["rms_px"] = result.rms_px;
  const auto& names = CameraModelParamNames(result.camera.model_id);
  nlohmann::json intr = nlohmann::json::object(), sd = nlohmann::json::object();
  for (size_t k = 0; k < names.size(); ++k) {
    intr[std::string(names[k])] = result.camera.params[k];
    if (!result.param_stddev.empty()) sd[std::string(names[k])] = result.param_stddev[k];
  }
  j["intrinsics"] = intr;
  if (!result.param_stddev.empty()) j["stddev"] = sd;
  j["views"] = nlohmann::json::array();
  for (size_t i = 0; i < result.cam_from_board.size(); ++i) {
    const Eigen::Matrix3d R = result.cam_from_board[i].RotationMatrix();
    const Eigen::Vector3d t = result.cam_from_board[i].translation;
    nlohmann::json v;
    v["R"] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
    v["t"] = {t.x(), t.y(), t.z()};
    if (i < result.views.size()) {
      v["name"] = result.views[i].name;
      v["rms_px"] = result.views[i].rms_px;
      v["mean_px"] = result.views[i].mean_px;
      v["max_px"] = result.views[i].max_px;
    }
    j["views"].push_back(v);
  }
  return j;
}

std::string ResidualTable(const std::vector<ViewResidual>& views) {
  std::ostringstream os;
  size_t w = 5;
  for (const ViewResidual& v : views) w = std::max(w, v.name.size());
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-*s %7s %10s %10s\n", static_cast<int>(w), "image", "points",
                "rms_px", "max_px");
  os << buf;
  int n = 0;
  double worst = 0;
  for (const ViewResidual& v : views) {
    std::snprintf(buf, sizeof(buf), "%-*s %7d %10.4f %10.4f\n", static_cast<int>(w), v.name.c_str(),
                  v.num_points, v.rms_px, v.max_px);
    os << buf;
    n += v.num_points;
    worst = std::max(worst, v.max_px);
  }
  std::snprintf(buf, sizeof(buf), "%-*s %7d %10.4f %10.4f\n", static_cast<int>(w), "all", n,
                OverallRms(views), worst);
  os << buf;
  return os.str();
}

nlohmann::json CameraParamsJson(const Camera& camera) {
  nlohmann::json params = nlohmann::json::object();
  const auto& names = CameraModelParamNames(camera.model_id);
  for (size_t i = 0; i < names.size() && i < camera.params.size(); ++i) {
    params[std::string(names[i])] = camera.params[i];
  }
  return params;
}

}  // namespace ocelli
