#include "ocelli/recon/marker_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "ocelli/util/check.h"

namespace ocelli {

std::string MarkerTrackerOptions::Validate() const {
  std::ostringstream os;
  std::string e;
  if (!(e = correspondence.Validate()).empty())
    os << "correspondence: " << e;
  else if (!(e = reconstruction.Validate()).empty())
    os << "reconstruction: " << e;
  else if (!(e = motion.Validate()).empty())
    os << "motion: " << e;
  else if (confirm_frames < 1)
    os << "confirm_frames must be >= 1 (got " << confirm_frames << ")";
  else if (!(max_coast_s >= 0))
    os << "max_coast_s must be >= 0 (got " << max_coast_s << ")";
  else if (!(turn_gate_factor >= 0))
    os << "turn_gate_factor must be >= 0 (got " << turn_gate_factor << ")";
  else if (!(reacquire_distance_mm >= 0))
    os << "reacquire_distance_mm must be >= 0 (got " << reacquire_distance_mm << ")";
  else if (!(reacquire_sigmas >= 0))
    os << "reacquire_sigmas must be >= 0 (got " << reacquire_sigmas << ")";
  else if (!(max_reacquire_distance_mm >= reacquire_distance_mm))
    os << "max_reacquire_distance_mm must be >= reacquire_distance_mm (got "
       << max_reacquire_distance_mm << ")";
  else if (id_map_ttl_frames < 1)
    os << "id_map_ttl_frames must be >= 1 (got " << id_map_ttl_frames << ")";
  else if (noise_window_points < 1)
    os << "noise_window_points must be >= 1 (got " << noise_window_points << ")";
  return os.str();
}

namespace {
const MarkerTrackerOptions& Checked(const MarkerTrackerOptions& o) {
  const std::string error = o.Validate();
  OCELLI_CHECK_MSG(error.empty(), "MarkerTrackerOptions: " << error);
  return o;
}
}  // namespace

namespace {
// Degrees of freedom of residuals before the noise estimate is grown up (no more trials).
constexpr double kYoungNoiseDof = 30;

int CamerasWithObservations(const FrameSet& frame_set) {
  int n = 0;
  for (const CameraObservations& co : frame_set.cameras) n += co.observations.empty() ? 0 : 1;
  return n;
}

// The correspondence's ray agreement grows with the detection noise of the triangulation.
CorrespondenceOptions WithNoise(const MarkerTrackerOptions& o) {
  CorrespondenceOptions c = o.correspondence;
  c.sigma_px = o.reconstruction.triangulation.sigma_px;
  return c;
}

}  // namespace

// A point's variance per axis for the filter: the mean of its covariance's diagonal
// (the filter keeps one variance for all axes); measurement_std^2 without a covariance.
double MarkerTracker3d::PointVariance(const Marker3d& m) const {
  const double v = m.covariance.trace() / 3.0;
  if (std::isfinite(v) && v > 0) return v;
  return options_.motion.measurement_std * options_.motion.measurement_std;
}

MarkerTracker3d::MarkerTracker3d(const Rig& rig, const MarkerTrackerOptions& options)
    : rig_(rig),
      options_(Checked(options)),
      correspondence_(rig, WithNoise(options)),
      reconstructor_(rig, options.reconstruction),
      sigma_px_(options.reconstruction.triangulation.sigma_px),
      id_maps_(rig.cameras.size()) {}

double MarkerTracker3d::UpdateNoiseEstimate(const NoiseSums& before) {
  const double least = options_.reconstruction.triangulation.sigma_px;
  if (!options_.estimate_noise) return least;
  const double keep = 1.0 - 1.0 / options_.noise_window_points;
  NoiseSums n = before;
  auto add = [&](double sum_sq_px2, double dof) {
    n.sum_sq_px2 = keep * n.sum_sq_px2 + sum_sq_px2;
    n.dof = keep * n.dof + dof;
  };
  for (const Marker3d& m : reconstruction_result_.markers) {
    const int dof = 2 * m.n_cameras - 3;
    if (dof < 1 || !std::isfinite(m.residual_px)) continue;
    add(m.n_cameras * m.residual_px * m.residual_px, dof);
  }
  const ReconstructionResult& r = reconstruction_result_;
  if (r.failed_dof > 0) add(r.failed_sum_sq_px2, r.failed_dof);
  noise_ = n;
  // Three degrees of freedom (one point in three cameras) before the estimate counts.
  if (n.dof < 3) return sigma_px_;
  estimated_sigma_px_ = std::sqrt(n.sum_sq_px2 / n.dof);
  return std::max(least, estimated_sigma_px_);
}

void MarkerTracker3d::UseNoise(double sigma_px) {
  sigma_px_ = sigma_px;
  correspondence_.set_sigma_px(sigma_px);
  reconstructor_.set_sigma_px(sigma_px);
}

int MarkerTracker3d::TrackIndex(MarkerId id) const {
  auto it = std::lower_bound(tracks_.begin(), tracks_.end(), id,
                             [](const Track& t, MarkerId v) { return t.id < v; });
  if (it == tracks_.end() || it->id != id) return -1;
  return static_cast<int>(it - tracks_.begin());
}

void MarkerTracker3d::AnnotateMarkerIds(FrameSet* frame_set) const {
  for (CameraObservations& co : frame_set->cameras) {
    const int c = rig_.IndexOf(co.camera_id);
    if (c < 0) continue;
    const auto& map = id_maps_[c];
    if (map.empty()) continue;
    for (Observation2d& o : co.observations) {
      if (!o.track_id.valid()) continue;
      auto it = map.find(o.track_id.value);
      if (it != map.end()) o.marker_id = it->second.marker;  // a live track's (id_maps_)
    }
  }
}

std::vector<Marker3d> MarkerTracker3d::Process(FrameSet frame_set) {
  std::vector<Marker3d> markers;
  Process(&frame_set, &markers);
  return markers;
}

void MarkerTracker3d::Process(FrameSet* frame_set, std::vector<Marker3d>* out) {
  const double t = frame_set->time_s;
  OCELLI_CHECK_MSG(t >= last_time_s_, "frame set " << frame_set->sequence << " at " << t
                                                   << " s is older than the last, "
                                                   << last_time_s_);
  last_time_s_ = t;
  ++frames_;

  using Clock = std::chrono::steady_clock;
  auto us = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::micro>(b - a).count();
  };
  const Clock::time_point t0 = Clock::now();
  // 1. Annotate, 2. correspond against the predictions, 3. reconstruct.
  AnnotateMarkerIds(frame_set);
  const Clock::time_point t1 = Clock::now();
  predicted_.clear();
  for (Track& tr : tracks_) {
    predicted_.push_back(PredictedMarker{tr.id, tr.filter.Predict(t)});
    tr.marker = -1;
  }
  correspondence_.Compute(*frame_set, predicted_, &correspondence_result_);
  const Clock::time_point t2 = Clock::now();
  reconstructor_.Reconstruct(*frame_set, correspondence_result_, &reconstruction_result_);
  // Noisier detections than the gates assume: match and triangulate again with the new
  // estimate while it grows by a third or more (the residuals the narrow gates let
  // through understate the noise, so it takes a few passes from a far-off start).
  // From a far-off start (detections scattering by pixels, gates set for tenths) nothing
  // may reconstruct at all, so there are no residuals to learn from: while the estimate
  // is young, a frame set with no marker but observations in two cameras or more is
  // tried with 4 and 16 times the noise, for the estimate only.
  bool trial = false;
  if (options_.estimate_noise && reconstruction_result_.markers.empty() &&
      noise_.dof < kYoungNoiseDof && CamerasWithObservations(*frame_set) >= 2) {
    for (const double factor : {4.0, 16.0}) {
      correspondence_.set_sigma_px(sigma_px_ * factor);
      reconstructor_.set_sigma_px(sigma_px_ * factor);
      correspondence_.Compute(*frame_set, predicted_, &correspondence_result_);
      reconstructor_.Reconstruct(*frame_set, correspondence_result_, &reconstruction_result_);
      trial = true;
      if (!reconstruction_result_.markers.empty() || reconstruction_result_.failed_dof > 0) break;
    }
    UseNoise(sigma_px_);
  }
  // Each pass counts this frame set's residuals once: from the sums before it.
  const NoiseSums before = noise_;
  for (int pass = 0; pass < 4; ++pass) {
    const double sigma = UpdateNoiseEstimate(before);
    const bool grew = sigma > sigma_px_ * 4.0 / 3.0;
    if (sigma != sigma_px_) UseNoise(sigma);
    if (!grew && !trial) break;
    // Again with the noise as estimated (always after a trial: its points are not
    // output).
    trial = false;
    correspondence_.Compute(*frame_set, predicted_, &correspondence_result_);
    reconstructor_.Reconstruct(*frame_set, correspondence_result_, &reconstruction_result_);
    if (!grew) break;
  }
  const Clock::time_point t3 = Clock::now();
  std::vector<Marker3d>& markers = reconstruction_result_.markers;

  // 4. Update. Markers of known tracks first.
  new_markers_.clear();
  for (int i = 0; i < static_cast<int>(markers.size()); ++i) {
    if (markers[i].id.valid()) {
      const int ti = TrackIndex(markers[i].id);
      OCELLI_CHECK_GE(ti, 0);
      tracks_[ti].marker = i;
    } else {
      new_markers_.push_back(i);
    }
  }
  // New markers near the prediction of an unseen track take its id, nearest pairs first.
  reacquire_pairs_.clear();
  for (int k : new_markers_) {
    for (int ti = 0; ti < static_cast<int>(tracks_.size()); ++ti) {
      if (tracks_[ti].marker >= 0) continue;
      const Track& tr = tracks_[ti];
      const double sigma = tr.filter.InnovationStd(t, PointVariance(markers[k]));
      const double gate =
          std::min(std::max({options_.reacquire_distance_mm, options_.reacquire_sigmas * sigma,
                             options_.turn_gate_factor * tr.filter.velocity().norm() *
                                 (t - tr.last_seen_s)}),
                   options_.max_reacquire_distance_mm);
      const double d = (predicted_[ti].p_in_world - markers[k].p_in_world).norm();
      if (d <= gate) reacquire_pairs_.push_back({d, {k, ti}});
    }
  }
  std::sort(reacquire_pairs_.begin(), reacquire_pairs_.end());
  for (const auto& [d, km] : reacquire_pairs_) {
    const auto [k, ti] = km;
    if (markers[k].id.valid() || tracks_[ti].marker >= 0) continue;
    markers[k].id = tracks_[ti].id;
    tracks_[ti].marker = k;
  }
  // Filters of the tracks seen, coasting of the others.
  for (Track& tr : tracks_) {
    if (tr.marker >= 0) {
      tr.filter.Update(markers[tr.marker].p_in_world, t, PointVariance(markers[tr.marker]));
      tr.missed = 0;
      tr.last_seen_s = t;
      ++tr.seen;
    } else {
      tr.filter.Coast(t);
      ++tr.missed;
    }
  }
  // The rest are new tracks (ids increase, so tracks_ stays ordered by id).
  for (int k : new_markers_) {
    if (markers[k].id.valid()) continue;
    markers[k].id = MarkerId(next_id_++);
    tracks_.push_back(Track{markers[k].id,
                            ConstantAccelerationFilter3d(options_.motion, markers[k].p_in_world, t,
                                                         PointVariance(markers[k])),
                            0, t, 1, k});
  }
  ended_.clear();
  std::erase_if(tracks_, [this, t](const Track& tr) {
    const bool ended = t - tr.last_seen_s > options_.max_coast_s ||
                       (tr.missed > 0 && tr.seen < options_.confirm_frames);
    if (ended) ended_.push_back(tr.id);  // in id order, as tracks_
    return ended;
  });
  if (!ended_.empty()) ForgetEndedMarkers(ended_);

  LearnIds(*frame_set);
  if (frames_ % 16 == 0) ForgetIds();

  out->clear();
  for (const Track& tr : tracks_) {
    if (tr.seen < options_.confirm_frames) continue;
    if (tr.marker >= 0) {
      out->push_back(markers[tr.marker]);
      Marker3d& m = out->back();
      m.filtered_p_in_world = tr.filter.position();
      m.velocity_mm_per_s = tr.filter.velocity();
      m.filtered_sd_mm = std::sqrt(tr.filter.axis_covariance()(0, 0));
      m.velocity_sd_mm_per_s = std::sqrt(tr.filter.axis_covariance()(1, 1));
    } else if (options_.output_coasting) {
      Marker3d m;
      m.id = tr.id;
      m.p_in_world = tr.filter.position();
      m.covariance = tr.filter.PredictedCovariance(t);
      m.n_cameras = 0;
      m.residual_px = 0;
      m.predicted = true;
      out->push_back(m);
    }
  }
  const Clock::time_point t4 = Clock::now();
  timing_ = MarkerTrackerTiming{us(t0, t1), us(t1, t2), us(t2, t3), us(t3, t4)};
}

void MarkerTracker3d::LearnIds(const FrameSet& frame_set) {
  // The 2-D tracks of the observations used in a marker now belong to that marker (the
  // newest association wins).
  const ReconstructionResult& rec = reconstruction_result_;
  const CorrespondenceResult& corr = correspondence_result_;
  for (int i = 0; i < static_cast<int>(rec.markers.size()); ++i) {
    const CorrespondenceGroup& g = corr.groups[rec.group_of_marker[i]];
    for (int m = g.begin; m < g.end; ++m) {
      if (!rec.member_inlier[m]) continue;
      const ObservationRef& ref = corr.members[m];
      const Observation2d& o = frame_set.cameras[ref.frame_camera].observations[ref.observation];
      if (!o.track_id.valid()) continue;
      IdEntry& e = id_maps_[ref.rig_camera][o.track_id.value];
      e.marker = rec.markers[i].id;
      e.last_frame = frames_;
    }
  }
  // A 2-D track that carried a marker id but was not used for that marker (dropped as
  // an outlier: it follows something else now) loses the id, so that next frame set it
  // is free to be adopted by, or to start, the marker it really sees.
  for (const CameraObservations& co : frame_set.cameras) {
    const int c = rig_.IndexOf(co.camera_id);
    if (c < 0) continue;
    auto& map = id_maps_[c];
    for (const Observation2d& o : co.observations) {
      if (!o.marker_id.valid() || !o.track_id.valid()) continue;
      auto it = map.find(o.track_id.value);
      if (it == map.end() || it->second.last_frame == frames_) continue;
      const int ti = TrackIndex(it->second.marker);
      if (ti >= 0 && tracks_[ti].marker >= 0) map.erase(it);  // its marker was seen without it
    }
  }
}

void MarkerTracker3d::ForgetEndedMarkers(const std::vector<MarkerId>& ended) {
  for (auto& map : id_maps_) {
    std::erase_if(map, [&ended](const auto& kv) {
      return std::binary_search(ended.begin(), ended.end(), kv.second.marker);
    });
  }
}

void MarkerTracker3d::ForgetIds() {
  for (auto& map : id_maps_) {
    // Ended markers' entries are gone already (ForgetEndedMarkers): only age counts.
    std::erase_if(map, [this](const auto& kv) {
      return frames_ - kv.second.last_frame > options_.id_map_ttl_frames;
    });
  }
}

}  // namespace ocelli
