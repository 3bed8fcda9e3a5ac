#include "ocelli/pipeline/evaluation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <tuple>

namespace ocelli {

EvaluationSummary EvaluateTracks(const std::vector<TrackRow>& tracks,
                                 const std::vector<TruthRow>& truth,
                                 const EvaluationOptions& options) {
  std::map<int64_t, std::vector<const TruthRow*>> truth_by_frame;
  std::map<int64_t, std::vector<const TrackRow*>> tracks_by_frame;
  for (const TruthRow& t : truth) truth_by_frame[t.frame].push_back(&t);
  for (const TrackRow& r : tracks) tracks_by_frame[r.frame].push_back(&r);

  EvaluationSummary s;
  std::map<int64_t, int64_t> last_track_of_marker;
  std::set<int64_t> ids;
  double sum_sq = 0;
  for (const auto& [frame, truths] : truth_by_frame) {
    ++s.frames;
    s.truth_instances += static_cast<int64_t>(truths.size());
    const auto it = tracks_by_frame.find(frame);
    if (it == tracks_by_frame.end()) continue;
    const auto& rows = it->second;
    std::vector<std::tuple<double, size_t, size_t>> pairs;
    for (size_t i = 0; i < truths.size(); ++i) {
      for (size_t j = 0; j < rows.size(); ++j) {
        const double d = (truths[i]->p_mm - rows[j]->p_mm).norm();
        const double gate =
            std::max(options.gate_mm, options.gate_sigmas * std::sqrt(3.0) * rows[j]->sd_mm);
        if (d <= gate) pairs.emplace_back(d, i, j);
      }
    }
    std::sort(pairs.begin(), pairs.end());
    std::vector<bool> truth_used(truths.size(), false), row_used(rows.size(), false);
    for (const auto& [d, i, j] : pairs) {
      if (truth_used[i] || row_used[j]) continue;
      truth_used[i] = row_used[j] = true;
      ++s.matched_instances;
      sum_sq += d * d;
      s.max_error_mm = std::max(s.max_error_mm, d);
      const int64_t marker = truths[i]->marker, id = rows[j]->id;
      ids.insert(id);
      auto last = last_track_of_marker.find(marker);
      if (last != last_track_of_marker.end() && last->second != id) ++s.id_switches;
      last_track_of_marker[marker] = id;
    }
    for (bool u : row_used) s.false_instances += u ? 0 : 1;
  }
  // Track rows in frames without truth count as false too.
  for (const auto& [frame, rows] : tracks_by_frame) {
    if (!truth_by_frame.count(frame)) s.false_instances += static_cast<int64_t>(rows.size());
  }
  s.coverage = s.truth_instances ? double(s.matched_instances) / s.truth_instances : 0.0;
  s.rmse_mm = s.matched_instances ? std::sqrt(sum_sq / s.matched_instances) : 0.0;
  s.distinct_track_ids = static_cast<int64_t>(ids.size());
  return s;
}

BodyEvaluation EvaluateBodies(const std::vector<BodyRow>& bodies,
                              const std::vector<BodyRow>& truth) {
  BodyEvaluation e;
  std::map<std::pair<int64_t, std::string>, const BodyRow*> truth_of;
  std::map<int64_t, std::vector<const BodyRow*>> truth_in_frame;
  for (const BodyRow& t : truth) {
    truth_of[{t.frame, t.body}] = &t;
    truth_in_frame[t.frame].push_back(&t);
  }
  e.truth_rows = static_cast<int64_t>(truth.size());
  double se_p = 0, se_r = 0;
  for (const BodyRow& b : bodies) {
    if (b.n_markers == 0) {
      ++e.predicted_rows;
      continue;
    }
    auto it = truth_of.find({b.frame, b.body});
    if (it == truth_of.end()) continue;
    const BodyRow& t = *it->second;
    ++e.measured_rows;
    const double dp = (b.p_mm - t.p_mm).norm();
    const Eigen::Quaterniond qb(b.q_wxyz[0], b.q_wxyz[1], b.q_wxyz[2], b.q_wxyz[3]);
    const Eigen::Quaterniond qt(t.q_wxyz[0], t.q_wxyz[1], t.q_wxyz[2], t.q_wxyz[3]);
    const double dr = qb.normalized().angularDistance(qt.normalized()) * 180.0 / M_PI;
    se_p += dp * dp;
    se_r += dr * dr;
    e.position_max_mm = std::max(e.position_max_mm, dp);
    e.orientation_max_deg = std::max(e.orientation_max_deg, dr);
    for (const BodyRow* other : truth_in_frame[b.frame]) {
      if (other->body != b.body && (b.p_mm - other->p_mm).norm() < dp) {
        ++e.swaps;
        break;
      }
    }
  }
  if (e.measured_rows > 0) {
    e.position_rmse_mm = std::sqrt(se_p / e.measured_rows);
    e.orientation_rmse_deg = std::sqrt(se_r / e.measured_rows);
  }
  e.coverage = e.truth_rows > 0 ? static_cast<double>(e.measured_rows) / e.truth_rows : 0;
  return e;
}

}  // namespace ocelli
