// Constant-acceleration motion model: a Kalman filter whose state is position,
// velocity and acceleration per axis, driven by white jerk noise. Bamrungthai & Sangveraphunsiri,
// section 5 predicts the "estimated objects" with "constant acceleration motion assumption during
// a short time interval"; this is that assumption made a proper filter, so the
// prediction also carries its uncertainty and irregular frame intervals (dropped
// frames, jittery triggers) are handled exactly.
//
// One template for 2-D tracks (pixels, seconds) and 3-D tracks (mm, seconds): Dim is
// the number of position axes. The units of the options are those of the positions.
//
// Model (per axis, state x = [p, v, a]^T, interval T = t_new - t_old >= 0):
//   x' = F x + w,   F = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],
//   w ~ N(0, q Q(T)),  Q(T) = [[T^5/20, T^4/8, T^3/6], [T^4/8, T^3/3, T^2/2],
//                             [T^3/6,  T^2/2, T]]
// (continuous white-noise jerk of power spectral density q = process_jerk_std^2,
// Bar-Shalom, Li & Kirubarajan, "Estimation with Applications to Tracking and
// Navigation", 2001, sec. 6.2.3), measurement z = p + n, n ~ N(0, measurement_std^2).
//
// The axes share noise levels and measurement times, so their covariances are equal:
// the filter keeps one 3x3 covariance for all axes (exact, and Dim times cheaper than a
// 3*Dim square one).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "ocelli/util/check.h"

namespace ocelli {

struct ConstantAccelerationOptions {
  // Square root of the power spectral density of the white jerk noise, in
  // unit/s^2.5 (unit = px or mm). A jerk j held for an interval T has roughly the
  // effect of q = j^2 T. Default: a 100 px circle at 1 rev/s has jerk ~2.5e4 px/s^3,
  // which at 30 Hz is q ~ (4.5e3)^2; 5000 follows that and still smooths noise.
  double process_jerk_std = 5000.0;
  // Standard deviation of the position measurement per axis (detector noise), in
  // unit. Default 0.5 px: sub-pixel sphere centres (detect/) are better than that.
  double measurement_std = 0.5;
  // Prior standard deviations of velocity (unit/s) and acceleration (unit/s^2) when a
  // track starts from a single position: wide, so two or three measurements decide.
  double initial_velocity_std = 1000.0;
  double initial_acceleration_std = 10000.0;
  // A track's second measurement starts its velocity: v = (z2 - z1) / T, with the
  // variance of that difference (Bar-Shalom et al. 2001, sec. 5.5.3, two-point
  // differencing), instead of the zero velocity of the prior, so a fast object's third
  // frame is predicted where it is.
  bool two_point_start = true;
  // Innovation-driven covariance inflation: when a measurement lies more than this many
  // standard deviations (Mahalanobis distance) from the prediction, the predicted
  // covariance is scaled so that it lies on that boundary before the update. An impact
  // or a sudden stop then moves the state onto the measurements at once instead of
  // dragging behind for many frames (a fading-memory filter only while the model is
  // wrong). 0 turns it off.
  double inflation_sigmas = 4.0;

  // Preset for 3-D tracks in mm: markers moved by hand or a robot at up to ~2 m/s,
  // triangulated to ~0.5 mm (the 3-D tracker replaces measurement_std by each point's
  // triangulation covariance).
  static ConstantAccelerationOptions ForMillimetres() {
    ConstantAccelerationOptions o;
    o.process_jerk_std = 20000.0;
    o.measurement_std = 0.5;
    o.initial_velocity_std = 2000.0;
    o.initial_acceleration_std = 20000.0;
    return o;
  }

  // Empty when valid, otherwise the name of the first bad field and why.
  std::string Validate() const;
  bool operator==(const ConstantAccelerationOptions&) const = default;
};

template <int Dim>
class ConstantAccelerationFilter {
 public:
  using Vec = Eigen::Matrix<double, Dim, 1>;
  using Mat = Eigen::Matrix<double, Dim, Dim>;

  // Starts a track at first_position seen at time_s, velocity and acceleration zero
  // with the options' prior uncertainty. Throws CheckError on invalid options.
  // first_variance > 0: the first position's variance per axis, else measurement_std^2.
  ConstantAccelerationFilter(const ConstantAccelerationOptions& options, const Vec& first_position,
                             double time_s, double first_variance = -1)
      : q_(options.process_jerk_std * options.process_jerk_std),
        r_(options.measurement_std * options.measurement_std),
        time_s_(time_s),
        first_time_s_(time_s),
        position_(first_position),
        velocity_(Vec::Zero()),
        acceleration_(Vec::Zero()),
        first_position_(first_position),
        initial_acceleration_var_(options.initial_acceleration_std *
                                  options.initial_acceleration_std),
        two_point_start_(options.two_point_start),
        inflation_sigmas_(options.inflation_sigmas) {
    const std::string error = options.Validate();
    OCELLI_CHECK_MSG(error.empty(), error);
    covariance_.setZero();
    if (first_variance > 0) first_variance_ = first_variance;
    covariance_(0, 0) = first_variance_;
    covariance_(1, 1) = options.initial_velocity_std * options.initial_velocity_std;
    covariance_(2, 2) = options.initial_acceleration_std * options.initial_acceleration_std;
  }

  // Position predicted at time_s >= time_s() (no state change): p + v T + a T^2 / 2.
  Vec Predict(double time_s) const {
    const double t = Interval(time_s);
    return position_ + t * velocity_ + (0.5 * t * t) * acceleration_;
  }

  // Covariance of the predicted position at time_s (state uncertainty only; add
  // measurement_std^2 * I for the covariance of the next measurement).
  Mat PredictedCovariance(double time_s) const {
    return PredictedAxisCovariance(Interval(time_s))(0, 0) * Mat::Identity();
  }

  // Standard deviation per axis of the next measurement at time_s about Predict(time_s):
  // sqrt(predicted position variance + measurement variance). Gates are multiples of it.
  double InnovationStd(double time_s, double measurement_variance = -1) const {
    const double r = measurement_variance >= 0 ? measurement_variance : r_;
    return std::sqrt(PredictedAxisCovariance(Interval(time_s))(0, 0) + r);
  }

  // Predicts to time_s, then corrects with the measured position.
  void Update(const Vec& measured_position, double time_s) {
    Update(measured_position, time_s, r_);
  }

  // The same with this measurement's own variance per axis (a triangulated point's
  // covariance, say) instead of measurement_std^2.
  void Update(const Vec& measured_position, double time_s, double measurement_variance) {
    OCELLI_CHECK_MSG(measurement_variance > 0 && std::isfinite(measurement_variance),
                     "measurement variance " << measurement_variance);
    const double r = measurement_variance;
    const double t = Interval(time_s);
    // The differencing interval runs from the first measurement, not from the last
    // coast: a track that missed the frames between its first two measurements would
    // otherwise take their whole distance as one frame's motion (twice the speed after
    // one missed frame, and a third frame predicted far off).
    const double t_first = time_s - first_time_s_;
    if (num_updates_ == 0 && two_point_start_ && t_first > 0) {
      // Two-point differencing: p = z2, v = (z2 - z1) / T; the first point's variance is
      // the one it was started with (covariance_(0, 0) before any coasting).
      const double r1 = first_variance_;
      prior_covariance_ = PredictedAxisCovariance(t);
      velocity_ = (measured_position - first_position_) / t_first;
      position_ = measured_position;
      acceleration_.setZero();
      covariance_.setZero();
      covariance_(0, 0) = r;
      covariance_(0, 1) = covariance_(1, 0) = r / t_first;
      covariance_(1, 1) = (r + r1) / (t_first * t_first);
      covariance_(2, 2) = initial_acceleration_var_;
      time_s_ = time_s;
      ++num_updates_;
      return;
    }
    Coast(time_s);
    const Vec innovation = measured_position - position_;
    // H = [1 0 0]: the gain is the first column of P over the innovation variance.
    double s = covariance_(0, 0) + r;
    if (inflation_sigmas_ > 0) {
      const double nis = innovation.squaredNorm() / s;  // Mahalanobis distance squared
      const double limit = inflation_sigmas_ * inflation_sigmas_;
      if (nis > limit) {
        // Scale P so that the innovation variance becomes |nu|^2 / limit.
        const double scale = std::max(
            1.0, (innovation.squaredNorm() / limit - r) / std::max(covariance_(0, 0), 1e-300));
        covariance_ *= scale;
        s = covariance_(0, 0) + r;
        ++num_inflations_;
      }
    }
    prior_covariance_ = covariance_;
    const Eigen::Vector3d k = covariance_.col(0) / s;
    position_ += k(0) * innovation;
    velocity_ += k(1) * innovation;
    acceleration_ += k(2) * innovation;
    // Joseph form (I-KH) P (I-KH)^T + K r K^T keeps P symmetric positive definite.
    Eigen::Matrix3d i_kh = Eigen::Matrix3d::Identity();
    i_kh.col(0) -= k;
    covariance_ = i_kh * covariance_ * i_kh.transpose() + r * k * k.transpose();
    ++num_updates_;
  }

  // Predicts to time_s without a measurement (a missed detection).
  void Coast(double time_s) {
    const double t = Interval(time_s);
    const Vec p = Predict(time_s);
    velocity_ += t * acceleration_;
    position_ = p;
    covariance_ = PredictedAxisCovariance(t);
    time_s_ = time_s;
  }

  const Vec& position() const { return position_; }
  Vec velocity() const { return velocity_; }
  Vec acceleration() const { return acceleration_; }
  double time_s() const { return time_s_; }
  int num_updates() const { return num_updates_; }        // measurements after the first
  int num_inflations() const { return num_inflations_; }  // updates that inflated P
  // Covariance of [p, v, a] of any one axis (all axes are equal, see above).
  const Eigen::Matrix3d& axis_covariance() const { return covariance_; }
  // The covariance predicted to the last Update's time before its correction, as used
  // (after any inflation): what a smoother needs (track/rts_smoother.h).
  const Eigen::Matrix3d& last_prior_axis_covariance() const { return prior_covariance_; }

 private:
  double Interval(double time_s) const {
    const double t = time_s - time_s_;
    OCELLI_CHECK_MSG(t >= 0, "time goes backwards: " << time_s << " < " << time_s_);
    return t;
  }

  Eigen::Matrix3d PredictedAxisCovariance(double t) const {
    Eigen::Matrix3d f;
    f << 1, t, 0.5 * t * t, 0, 1, t, 0, 0, 1;
    const double t2 = t * t, t3 = t2 * t, t4 = t3 * t, t5 = t4 * t;
    Eigen::Matrix3d q;
    q << t5 / 20, t4 / 8, t3 / 6, t4 / 8, t3 / 3, t2 / 2, t3 / 6, t2 / 2, t;
    return f * covariance_ * f.transpose() + q_ * q;
  }

  double q_;  // jerk power spectral density
  double r_;  // measurement variance
  double time_s_;
  double first_time_s_;  // of the first measurement
  Vec position_;
  Vec velocity_;
  Vec acceleration_;
  Eigen::Matrix3d covariance_;
  Eigen::Matrix3d prior_covariance_ = Eigen::Matrix3d::Zero();
  Vec first_position_;
  double initial_acceleration_var_;
  double first_variance_ = r_;
  bool two_point_start_;
  double inflation_sigmas_;
  int num_updates_ = 0;
  int num_inflations_ = 0;
};

using ConstantAccelerationFilter2d = ConstantAccelerationFilter<2>;
using ConstantAccelerationFilter3d = ConstantAccelerationFilter<3>;

}  // namespace ocelli
