// Vectors of independent draws from one distribution, x first. Written as
// Eigen::Vector2d(d(rng), d(rng)) the order of the draws would be the compiler's (a
// call's arguments are evaluated in no fixed order: GCC right to left, clang left to
// right), and a seed would give other scenes, noise and benchmark inputs under another
// compiler.
#pragma once

#include <Eigen/Core>

namespace ocelli {

template <class Distribution, class Rng>
Eigen::Vector2d DrawVector2(Distribution& d, Rng& rng) {
  const double x = d(rng);
  const double y = d(rng);
  return {x, y};
}

// x from dx, then y from dy.
template <class DistributionX, class DistributionY, class Rng>
Eigen::Vector2d DrawVectors2(DistributionX& dx, DistributionY& dy, Rng& rng) {
  const double x = dx(rng);
  const double y = dy(rng);
  return {x, y};
}

template <class Distribution, class Rng>
Eigen::Vector3d DrawVector3(Distribution& d, Rng& rng) {
  const double x = d(rng);
  const double y = d(rng);
  const double z = d(rng);
  return {x, y, z};
}

template <class Distribution, class Rng>
Eigen::Vector4d DrawVector4(Distribution& d, Rng& rng) {
  const double x = d(rng);
  const double y = d(rng);
  const double z = d(rng);
  const double w = d(rng);
  return {x, y, z, w};
}

}  // namespace ocelli
