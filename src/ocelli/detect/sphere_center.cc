#include "ocelli/detect/sphere_center.h"

namespace ocelli {

int CorrectSphereCenters(const Camera& camera, double sphere_radius_mm,
                         std::vector<Detection>* detections, const SphereCenterOptions& options) {
  int corrected = 0;
  for (Detection& d : *detections) {
    if (d.clipped || d.merged) continue;
    Result<SphereCenterResult> r =
        CorrectSphereCenter(camera, sphere_radius_mm, d.uv_px, d.radius_px, options);
    if (!r.ok()) continue;
    d.uv_px = r->uv_px;
    ++corrected;
  }
  return corrected;
}

int CorrectSphereCenters(SphereCenterTable* table, std::vector<Detection>* detections) {
  int corrected = 0;
  for (Detection& d : *detections) {
    if (d.clipped || d.merged) continue;
    Result<Eigen::Vector2d> r = table->Correct(d.uv_px, d.radius_px);
    if (!r.ok()) continue;
    d.uv_px = *r;
    ++corrected;
  }
  return corrected;
}

}  // namespace ocelli
