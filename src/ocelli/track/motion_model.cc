#include "ocelli/track/motion_model.h"

#include <cmath>

namespace ocelli {

namespace {
bool PositiveFinite(double v) { return std::isfinite(v) && v > 0; }
}  // namespace

std::string ConstantAccelerationOptions::Validate() const {
  if (!PositiveFinite(process_jerk_std)) {
    return "ConstantAccelerationOptions.process_jerk_std must be > 0 and finite, got " +
           std::to_string(process_jerk_std);
  }
  if (!PositiveFinite(measurement_std)) {
    return "ConstantAccelerationOptions.measurement_std must be > 0 and finite, got " +
           std::to_string(measurement_std);
  }
  if (!PositiveFinite(initial_velocity_std)) {
    return "ConstantAccelerationOptions.initial_velocity_std must be > 0 and finite, got " +
           std::to_string(initial_velocity_std);
  }
  if (!PositiveFinite(initial_acceleration_std)) {
    return "ConstantAccelerationOptions.initial_acceleration_std must be > 0 and finite, got " +
           std::to_string(initial_acceleration_std);
  }
  if (!(inflation_sigmas >= 0) || !std::isfinite(inflation_sigmas)) {
    return "ConstantAccelerationOptions.inflation_sigmas must be >= 0 and finite, got " +
           std::to_string(inflation_sigmas);
  }
  return "";
}

}  // namespace ocelli
