#include "ocelli/pipeline/main_stage.h"

#include <algorithm>
#include <memory>

#include "ocelli/util/check.h"

namespace ocelli {

std::string MainStageOptions::Validate() const {
  if (std::string e = tracker.Validate(); !e.empty()) return e;
  if (std::string e = body_tracker.Validate(); !e.empty()) return "body_tracker: " + e;
  if (std::string e = CheckBodySet(bodies); !e.empty()) return "bodies: " + e;
  return "";
}

struct MainStage::Impl {
  Rig rig;  // owned here: MarkerTracker3d keeps a reference
  MarkerTracker3d tracker;
  std::unique_ptr<BodyTracker> bodies;  // null without body definitions
  FrameSet scratch;
  std::vector<Marker3d> markers;
  std::vector<BodyPose> no_bodies;
  Impl(const Rig& r, const MainStageOptions& o) : rig(r), tracker(rig, o.tracker) {
    if (!o.bodies.empty()) {
      // One detection noise for the whole main side: the triangulation's.
      BodyTrackerOptions b = o.body_tracker;
      b.sigma_px = o.tracker.reconstruction.triangulation.sigma_px;
      bodies = std::make_unique<BodyTracker>(rig, o.bodies, b);
    }
  }
  // The observations of *frame_set get the marker each was triangulated into in this
  // frame set (the body pose's refinement looks them up by it); the others none.
  void MarkCurrentIds(FrameSet* frame_set) const {
    for (CameraObservations& co : frame_set->cameras)
      for (Observation2d& o : co.observations) o.marker_id = MarkerId::Invalid();
    const ReconstructionResult& rec = tracker.last_reconstruction();
    const CorrespondenceResult& corr = tracker.last_correspondence();
    for (size_t i = 0; i < rec.markers.size(); ++i) {
      const CorrespondenceGroup& g = corr.groups[rec.group_of_marker[i]];
      for (int m = g.begin; m < g.end; ++m) {
        if (!rec.member_inlier[m]) continue;
        const ObservationRef& ref = corr.members[m];
        frame_set->cameras[ref.frame_camera].observations[ref.observation].marker_id =
            rec.markers[i].id;
      }
    }
  }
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
  if (impl_->bodies) {
    impl_->MarkCurrentIds(&impl_->scratch);
    impl_->bodies->Process(impl_->scratch, frame_set.time_s, &impl_->markers);
    // Renamed markers keep the output ordered by id.
    std::sort(impl_->markers.begin(), impl_->markers.end(),
              [](const Marker3d& a, const Marker3d& b) { return a.id < b.id; });
  }
  return impl_->markers;
}

const std::vector<BodyPose>& MainStage::last_bodies() const {
  static const std::vector<BodyPose> kNone;
  return impl_->bodies ? impl_->bodies->last_poses() : kNone;
}

const Rig& MainStage::rig() const { return impl_->rig; }

double MainStage::noise_sigma_px() const { return impl_->tracker.noise_sigma_px(); }

}  // namespace ocelli
