// One sphere found in one image.
#pragma once

#include <Eigen/Core>

namespace ocelli {

struct Detection {
  // Centre in pixels of the image as captured (origin: centre of the top-left pixel).
  // After sphere-centre correction (detect/sphere_center.h) this is the projection of
  // the sphere's centre, otherwise the centre of the imaged blob/ellipse.
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();
  double radius_px = 0;  // mean radius of the imaged disc
  double score = 0;      // detector-specific quality in [0, 1], higher is better
  bool clipped = false;  // touches the image border: centre is unreliable
  bool merged = false;   // looks like several touching spheres
};

}  // namespace ocelli
