#include "ocelli/track/rts_smoother.h"

#include <Eigen/Dense>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {

namespace {
Eigen::Matrix3d Transition(double t) {
  Eigen::Matrix3d f;
  f << 1, t, 0.5 * t * t, 0, 1, t, 0, 0, 1;
  return f;
}

TrackEstimate Estimate(const Eigen::Matrix3d& x, const Eigen::Matrix3d& p) {
  TrackEstimate e;
  e.position = x.row(0).transpose();
  e.velocity = x.row(1).transpose();
  e.position_sd = std::sqrt(std::max(p(0, 0), 0.0));
  e.velocity_sd = std::sqrt(std::max(p(1, 1), 0.0));
  return e;
}
}  // namespace

TrackEstimates FilterAndSmooth(std::span<const double> times_s,
                               std::span<const Eigen::Vector3d> positions,
                               std::span<const double> variances,
                               const ConstantAccelerationOptions& options) {
  const size_t n = times_s.size();
  OCELLI_CHECK_EQ(positions.size(), n);
  OCELLI_CHECK_EQ(variances.size(), n);
  TrackEstimates out;
  if (n == 0) return out;
  ConstantAccelerationOptions o = options;
  o.two_point_start = false;
  ConstantAccelerationFilter3d filter(o, positions[0], times_s[0], variances[0]);
  // Per sample: the filtered state (rows p, v, a; columns the axes) and covariance, and
  // the covariance predicted to it from the sample before (as used, after inflation).
  std::vector<Eigen::Matrix3d> x(n), p(n), p_prior(n);
  auto state = [&filter] {
    Eigen::Matrix3d s;
    s.row(0) = filter.position().transpose();
    s.row(1) = filter.velocity().transpose();
    s.row(2) = filter.acceleration().transpose();
    return s;
  };
  x[0] = state();
  p[0] = filter.axis_covariance();
  p_prior[0] = p[0];
  for (size_t k = 1; k < n; ++k) {
    OCELLI_CHECK_MSG(times_s[k] >= times_s[k - 1], "sample times go backwards at " << k);
    filter.Update(positions[k], times_s[k], variances[k]);
    x[k] = state();
    p[k] = filter.axis_covariance();
    p_prior[k] = filter.last_prior_axis_covariance();
  }
  out.filtered.reserve(n);
  for (size_t k = 0; k < n; ++k) out.filtered.push_back(Estimate(x[k], p[k]));
  // Backward pass: x_s(k) = x(k) + C (x_s(k+1) - F x(k)), C = P(k) F^T P_prior(k+1)^-1.
  Eigen::Matrix3d xs = x[n - 1], ps = p[n - 1];
  out.smoothed.resize(n);
  out.smoothed[n - 1] = Estimate(xs, ps);
  for (size_t k = n - 1; k-- > 0;) {
    const Eigen::Matrix3d f = Transition(times_s[k + 1] - times_s[k]);
    const Eigen::Matrix3d c = p[k] * f.transpose() * p_prior[k + 1].inverse();
    xs = x[k] + c * (xs - f * x[k]);
    ps = p[k] + c * (ps - p_prior[k + 1]) * c.transpose();
    out.smoothed[k] = Estimate(xs, ps);
  }
  return out;
}

}  // namespace ocelli
