#include "ocelli/track/tracker2d.h"

#include <algorithm>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {

std::string Tracker2dOptions::Validate() const {
  if (std::string e = motion.Validate(); !e.empty()) return "Tracker2dOptions.motion: " + e;
  if (std::string e = association.Validate(); !e.empty()) {
    return "Tracker2dOptions.association: " + e;
  }
  if (!(gate_sigmas >= 0) || !std::isfinite(gate_sigmas)) {
    return "Tracker2dOptions.gate_sigmas must be >= 0, got " + std::to_string(gate_sigmas);
  }
  if (!(turn_gate_factor >= 0) || !std::isfinite(turn_gate_factor)) {
    return "Tracker2dOptions.turn_gate_factor must be >= 0, got " +
           std::to_string(turn_gate_factor);
  }
  if (max_coast_frames < 0) {
    return "Tracker2dOptions.max_coast_frames must be >= 0, got " +
           std::to_string(max_coast_frames);
  }
  return "";
}

namespace {
const Tracker2dOptions& Checked(const Tracker2dOptions& options) {
  const std::string error = options.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
  return options;
}
}  // namespace

Tracker2d::Tracker2d(const Tracker2dOptions& options)
    : options_(Checked(options)), associator_(options.association) {}

std::vector<Observation2d> Tracker2d::Update(const std::vector<Detection>& detections,
                                             double time_s) {
  OCELLI_CHECK_MSG(frames_ == 0 || time_s >= last_time_s_,
                   "frame time goes backwards: " << time_s << " < " << last_time_s_);
  last_time_s_ = time_s;
  ++frames_;
  const int nd = static_cast<int>(detections.size());
  const int nt = static_cast<int>(tracks_.size());

  // Estimated objects: every track's prediction at this frame's time.
  distances_.resize(nd, nt);
  const double d_max = options_.association.d_max;
  // A track's covariance gate as of its last measurement: coasting tracks keep it, as
  // their covariance grows with every missed frame and their gate would soon cover the
  // tracks around them (on crossing-12 that cost 60 % more ID switches). A marker gone
  // for long comes back through the 3-D stage's re-acquisition instead.
  auto covariance_gate = [&](int j) {
    Track& t = tracks_[j];
    if (t.consecutive_misses == 0) {
      t.covariance_gate_px = options_.gate_sigmas * t.filter.InnovationStd(time_s);
    }
    return t.covariance_gate_px;
  };
  for (int j = 0; j < nt; ++j) {
    const ConstantAccelerationFilter<2>& f = tracks_[j].filter;
    const Eigen::Vector2d predicted = f.Predict(time_s);
    const double interval = time_s - f.time_s();
    const double gate = std::max(
        {d_max, covariance_gate(j), options_.turn_gate_factor * f.velocity().norm() * interval});
    const double to_d_max = d_max / gate;
    for (int i = 0; i < nd; ++i) {
      distances_(i, j) = (detections[i].uv_px - predicted).norm() * to_d_max;
    }
  }
  last_association_ = associator_.Solve(options_.method, distances_);
  const std::vector<int>& object_of_detection = last_association_.object_of_detection;

  std::vector<Observation2d> observations(nd);
  std::vector<uint8_t> associated(nt, 0);
  for (int i = 0; i < nd; ++i) {
    Observation2d& o = observations[i];
    o.uv_px = detections[i].uv_px;
    o.radius_px = detections[i].radius_px;
    o.score = detections[i].score;
    const int j = object_of_detection[i];
    if (j >= 0) {
      Track& t = tracks_[j];
      associated[j] = 1;
      if (detections[i].merged && options_.skip_merged_updates) {
        t.filter.Coast(time_s);  // the blob's centre is not this sphere's: predict only
      } else {
        t.filter.Update(detections[i].uv_px, time_s);
      }
      ++t.hits;
      t.consecutive_misses = 0;
      o.track_id = t.id;
      o.marker_id = t.marker_id;
    }
  }
  for (int j = 0; j < nt; ++j) {
    ++tracks_[j].age_frames;
    if (associated[j]) continue;
    tracks_[j].filter.Coast(time_s);
    ++tracks_[j].consecutive_misses;
  }
  // Delete tracks that missed more than k frames in a row (order of the rest kept).
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) {
                                 return t.consecutive_misses > options_.max_coast_frames;
                               }),
                tracks_.end());
  // New tracks from the detections associated with the null object.
  for (int i = 0; i < nd; ++i) {
    if (object_of_detection[i] >= 0) continue;
    if (detections[i].merged && options_.skip_merged_updates) continue;
    Track t{Track2dId(next_id_++), MarkerId::Invalid(),
            ConstantAccelerationFilter<2>(options_.motion, detections[i].uv_px, time_s)};
    observations[i].track_id = t.id;
    tracks_.push_back(std::move(t));
  }
  return observations;
}

bool Tracker2d::SetMarkerId(Track2dId track, MarkerId marker) {
  for (Track& t : tracks_) {
    if (t.id == track) {
      t.marker_id = marker;
      return true;
    }
  }
  return false;
}

std::vector<Track2dState> Tracker2d::tracks() const {
  std::vector<Track2dState> states;
  states.reserve(tracks_.size());
  for (const Track& t : tracks_) {
    Track2dState s;
    s.id = t.id;
    s.marker_id = t.marker_id;
    s.position_px = t.filter.position();
    s.velocity_px_per_s = t.filter.velocity();
    s.acceleration_px_per_s2 = t.filter.acceleration();
    s.hits = t.hits;
    s.consecutive_misses = t.consecutive_misses;
    s.age_frames = t.age_frames;
    s.last_time_s = t.filter.time_s();
    states.push_back(s);
  }
  return states;
}

}  // namespace ocelli
