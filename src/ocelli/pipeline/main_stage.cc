#include "ocelli/pipeline/main_stage.h"

#include "ocelli/util/check.h"

namespace ocelli {

struct MainStage::Impl {
  Rig rig;  // owned here: MarkerTracker3d keeps a reference
  MarkerTracker3d tracker;
  FrameSet scratch;
  std::vector<Marker3d> markers;
  Impl(const Rig& r, const MainStageOptions& o) : rig(r), tracker(rig, o.tracker) {}
};

MainStage::MainStage(const Rig& rig, const MainStageOptions& options) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "MainStageOptions: " << e);
  impl_ = std::make_unique<Impl>(rig, options);
}
MainStage::~MainStage() = default;
MainStage::MainStage(MainStage&&) noexcept = default;
MainStage& MainStage::operator=(MainStage&&) noexcept = default;

std::vector<Marker3d> MainStage::Process(const FrameSet& frame_set) {
  impl_->scratch = frame_set;  // copy-assign keeps the buffers' capacity
  impl_->tracker.Process(&impl_->scratch, &impl_->markers);
  return impl_->markers;
}

const Rig& MainStage::rig() const { return impl_->rig; }

}  // namespace ocelli
