#include "ocelli/cluster/assembler.h"

#include <algorithm>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {

std::string AssemblerOptions::Validate() const {
  if (deadline_ns <= 0) return "deadline must be > 0";
  if (max_open == 0) return "max_open must be > 0";
  if (max_deadline_ns < 0) return "max_deadline must be >= 0";
  if (!(deadline_margin >= 1) || !std::isfinite(deadline_margin))
    return "deadline_margin must be >= 1";
  if (arrival_half_life_ns <= 0) return "arrival_half_life must be > 0";
  return "";
}

namespace {
// Released sets remembered for measuring late observations: a few seconds of frames.
constexpr size_t kRememberedReleases = 1024;
}  // namespace

FrameSetAssembler::FrameSetAssembler(const AssemblerOptions& options) : options_(options) {
  const std::string error = options_.Validate();
  OCELLI_CHECK_MSG(error.empty(), error);
  stats_.deadline_ns = options_.deadline_ns;
}

void FrameSetAssembler::NoteArrival(int64_t arrival_ns, int64_t now_ns) {
  const int64_t elapsed = std::max<int64_t>(now_ns - latest_arrival_at_ns_, 0);
  const double decayed =
      latest_arrival_ns_ * std::exp2(-double(elapsed) / double(options_.arrival_half_life_ns));
  latest_arrival_ns_ = std::max(decayed, double(std::max<int64_t>(arrival_ns, 0)));
  latest_arrival_at_ns_ = now_ns;
  stats_.latest_arrival_ns = static_cast<int64_t>(latest_arrival_ns_);
  stats_.deadline_ns = DeadlineNs();
}

int64_t FrameSetAssembler::DeadlineNs() const {
  const double followed = options_.deadline_margin * latest_arrival_ns_;
  const int64_t cap = std::max(options_.deadline_ns, options_.max_deadline_ns);
  return std::clamp(static_cast<int64_t>(std::min(followed, 1e18)), options_.deadline_ns, cap);
}

void FrameSetAssembler::Open(int64_t sequence, double time_s, std::vector<CameraId> cameras,
                             int64_t now_ns) {
  if (sequence <= last_released_ || open_.count(sequence) != 0) return;
  Slot slot;
  slot.set.frame_set.sequence = sequence;
  slot.set.frame_set.time_s = time_s;
  slot.set.opened_ns = now_ns;
  std::sort(cameras.begin(), cameras.end());
  cameras.erase(std::unique(cameras.begin(), cameras.end()), cameras.end());
  slot.expected = std::move(cameras);
  open_.emplace(sequence, std::move(slot));
  ++stats_.opened;
  // Bounded: the oldest set goes out early rather than memory growing.
  while (open_.size() > options_.max_open) {
    auto oldest = open_.begin();
    Slot s = std::move(oldest->second);
    open_.erase(oldest);
    ready_.push_back(Release(std::move(s), /*forced=*/true));
  }
}

bool FrameSetAssembler::Add(CameraObservations observations, double time_s, int64_t sent_wall_ns,
                            int64_t now_ns, const std::vector<CameraId>* open_with) {
  const int64_t sequence = observations.sequence;
  if (sequence <= last_released_) {
    ++stats_.late;
    // How late it is tells how long the cluster's frames can take: the next wait follows.
    auto r = released_opened_.find(sequence);
    if (r != released_opened_.end()) NoteArrival(now_ns - r->second, now_ns);
    return false;
  }
  auto it = open_.find(sequence);
  if (it == open_.end()) {
    if (open_with == nullptr) {
      ++stats_.unexpected;
      return false;
    }
    Open(sequence, time_s, *open_with, now_ns);
    it = open_.find(sequence);
    if (it == open_.end()) {  // released at once (max_open reached by older sets)
      ++stats_.late;
      return false;
    }
  }
  Slot& slot = it->second;
  const CameraId camera = observations.camera_id;
  if (!std::binary_search(slot.expected.begin(), slot.expected.end(), camera)) {
    ++stats_.unexpected;
    return false;
  }
  if (slot.received.count(camera) != 0) {
    ++stats_.duplicates;
    return false;
  }
  if (sent_wall_ns > 0) {
    if (slot.set.first_sent_wall_ns == 0 || sent_wall_ns < slot.set.first_sent_wall_ns) {
      slot.set.first_sent_wall_ns = sent_wall_ns;
    }
    slot.set.last_sent_wall_ns = std::max(slot.set.last_sent_wall_ns, sent_wall_ns);
  }
  // The scene time the cameras report is authoritative (the trigger only estimates it).
  if (slot.received.empty()) slot.set.frame_set.time_s = time_s;
  slot.received.emplace(camera, std::move(observations));
  NoteArrival(now_ns - slot.set.opened_ns, now_ns);
  return true;
}

void FrameSetAssembler::ForgetCamera(CameraId camera) {
  for (auto& [seq, slot] : open_) {
    if (slot.received.count(camera) != 0) continue;  // it did report for this one
    auto e = std::find(slot.expected.begin(), slot.expected.end(), camera);
    if (e != slot.expected.end()) {
      slot.expected.erase(e);
      slot.set.missing.push_back(camera);
    }
  }
}

AssembledSet FrameSetAssembler::Release(Slot slot, bool forced) {
  AssembledSet out = std::move(slot.set);
  for (auto& [camera, obs] : slot.received) out.frame_set.cameras.push_back(std::move(obs));
  for (CameraId c : slot.expected) {
    if (slot.received.count(c) == 0) out.missing.push_back(c);
  }
  std::sort(out.missing.begin(), out.missing.end());
  out.complete = out.missing.empty();
  if (forced) {
    ++stats_.forced;
  } else if (out.complete) {
    ++stats_.complete;
  } else {
    ++stats_.incomplete;
  }
  last_released_ = std::max(last_released_, out.frame_set.sequence);
  released_opened_[out.frame_set.sequence] = out.opened_ns;
  while (released_opened_.size() > kRememberedReleases) {
    released_opened_.erase(released_opened_.begin());
  }
  return out;
}

std::vector<AssembledSet> FrameSetAssembler::Poll(int64_t now_ns) {
  std::vector<AssembledSet> out = std::move(ready_);
  ready_.clear();
  while (!open_.empty()) {
    auto it = open_.begin();
    Slot& slot = it->second;
    const bool complete = slot.received.size() == slot.expected.size();
    const bool expired = now_ns - slot.set.opened_ns >= DeadlineNs();
    if (!complete && !expired) break;  // in order: later sets wait at most one deadline
    Slot s = std::move(slot);
    open_.erase(it);
    out.push_back(Release(std::move(s), /*forced=*/false));
  }
  return out;
}

std::optional<int64_t> FrameSetAssembler::NextDeadlineNs() const {
  if (open_.empty()) return std::nullopt;
  return open_.begin()->second.set.opened_ns + DeadlineNs();
}

}  // namespace ocelli
