// Sphere-centre correction of detections: the centre of each sphere's image (what a
// detector measures) replaced by the image of the sphere's centre (what triangulation
// needs). The geometry, and why it matters, is in camera/sphere_image.h.
#pragma once

#include <vector>

#include "ocelli/camera/camera.h"
#include "ocelli/camera/sphere_image.h"
#include "ocelli/scene/detection.h"

namespace ocelli {

// Applies the correction to every detection in place (uv_px becomes the projected
// centre). Detections that are clipped or merged are left as they are (their blob
// centre is not a silhouette centroid). Returns how many were corrected.
int CorrectSphereCenters(const Camera& camera, double sphere_radius_mm,
                         std::vector<Detection>* detections,
                         const SphereCenterOptions& options = {});

// The same through a camera's tabulated correction (SphereCenterTable): the live path,
// where one camera's detections are corrected frame after frame.
int CorrectSphereCenters(SphereCenterTable* table, std::vector<Detection>* detections);

}  // namespace ocelli
