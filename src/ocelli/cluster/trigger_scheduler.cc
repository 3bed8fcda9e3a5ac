#include "ocelli/cluster/trigger_scheduler.h"

#include <algorithm>
#include <cmath>

namespace ocelli {

TriggerScheduler::TriggerScheduler(const TriggerSchedulerOptions& options)
    : options_(options),
      period_ns_(options.rate_hz > 0 ? static_cast<int64_t>(std::llround(1e9 / options.rate_hz))
                                     : 0) {}

bool TriggerScheduler::CamerasAllowTriggering(const std::vector<CameraId>& online) const {
  if (online.empty()) return false;
  if (triggering_started_) return true;
  for (CameraId c : options_.wait_for_cameras) {
    if (!std::binary_search(online.begin(), online.end(), c)) return false;
  }
  return true;
}

bool TriggerScheduler::CamerasReady(const std::vector<CameraId>& online) {
  const bool ready = CamerasAllowTriggering(online);
  if (ready) triggering_started_ = true;
  return ready;
}

bool TriggerScheduler::SequenceHeldBack(int in_flight) const {
  const bool more = options_.num_frames == 0 || next_sequence_ < options_.num_frames;
  return options_.mode != TriggerMode::kSequence || paused_ || !more ||
         in_flight >= options_.max_in_flight;
}

std::optional<ScheduledTrigger> TriggerScheduler::NextTrigger(int64_t now,
                                                              const std::vector<CameraId>& online,
                                                              int in_flight) {
  const bool ready = CamerasReady(online);
  if (!ready || SequenceHeldBack(in_flight) || now < next_trigger_ns_) return std::nullopt;
  ScheduledTrigger t;
  t.sequence = next_sequence_++;
  t.time_s = options_.start_time_s + t.sequence * options_.frame_period_s;
  t.cameras = online;
  t.primary = options_.primary_camera;
  if (!std::binary_search(online.begin(), online.end(), t.primary)) t.primary = online.front();
  next_trigger_ns_ = period_ns_ > 0 ? std::max(next_trigger_ns_ + period_ns_, now) : now;
  return t;
}

ControlMsg TriggerScheduler::Start() const {
  ControlMsg start;
  start.command = ControlMsg::Command::kStart;
  start.start_wall_ns = free_start_wall_ns_;
  start.period_ns = period_ns_;
  return start;
}

std::optional<ControlMsg> TriggerScheduler::FreeRunningStart(int64_t now_wall,
                                                             const std::vector<CameraId>& online) {
  const bool ready = CamerasReady(online);
  if (options_.mode != TriggerMode::kFreeRunning || !ready || free_running_started_ || paused_) {
    return std::nullopt;
  }
  free_running_started_ = true;
  free_start_wall_ns_ = now_wall + kFreeRunningStartLeadNs;
  return Start();
}

std::optional<ControlMsg> TriggerScheduler::StartForLateNode() const {
  if (options_.mode != TriggerMode::kFreeRunning || !free_running_started_ || paused_) {
    return std::nullopt;
  }
  return Start();
}

std::optional<ControlMsg> TriggerScheduler::SetPaused(bool paused, int64_t now) {
  if (paused == paused_) return std::nullopt;
  paused_ = paused;
  if (options_.mode == TriggerMode::kSequence) {
    if (!paused) next_trigger_ns_ = now;
    return std::nullopt;
  }
  if (!free_running_started_) return std::nullopt;
  if (!paused) return Start();
  ControlMsg stop;
  stop.command = ControlMsg::Command::kStop;
  return stop;
}

std::optional<int64_t> TriggerScheduler::NextDueNs(const std::vector<CameraId>& online,
                                                   int in_flight) const {
  if (SequenceHeldBack(in_flight) || !CamerasAllowTriggering(online)) return std::nullopt;
  return next_trigger_ns_;
}

}  // namespace ocelli
