// From correspondence groups to 3-D markers: each group is triangulated (normalised DLT,
// LM on the distorted reprojection error, covariance; recon/triangulate.h), then the
// observation with the largest reprojection error is dropped while it exceeds
// max_reprojection_error_px and at least min_cameras remain, re-triangulating each time.
// Bamrungthai & Sangveraphunsiri, section 6 step 8 ("recalculated reconstruction positions ...
// using linear triangulation") with Sangveraphunsiri et al.'s (2009) LM refinement.
#pragma once

#include <string>
#include <vector>

#include "ocelli/camera/rig.h"
#include "ocelli/recon/correspondence.h"
#include "ocelli/recon/triangulate.h"
#include "ocelli/scene/frame_set.h"
#include "ocelli/scene/marker3d.h"

namespace ocelli {

struct ReconstructorOptions {
  TriangulationOptions triangulation;
  // An observation farther than this from its reprojection is an outlier, px. 2 px:
  // ~7 sigma of a sub-pixel detector, well below a wrong match (> d_max ~ 20 px).
  double max_reprojection_error_px = 2.0;
  // ... or reprojection_sigmas standard deviations of the detection noise
  // (triangulation.sigma_px) when that is larger: a 2-D residual of a Gaussian
  // detection is beyond 4 sigma with probability exp(-8) = 0.03 %, so noisy detections
  // (far cameras, small blobs) are not thrown away as outliers. 0: the fixed limit only.
  double reprojection_sigmas = 4.0;
  // Fewest cameras a marker is triangulated from (>= 2).
  int min_cameras = 2;
  std::string Validate() const;
  bool operator==(const ReconstructorOptions&) const = default;
};

struct ReconstructionResult {
  std::vector<Marker3d> markers;     // one per group that triangulated, in group order
  std::vector<int> group_of_marker;  // index into CorrespondenceResult::groups
  // Per CorrespondenceResult::members: whether it is in its marker's final triangulation.
  std::vector<char> member_inlier;
  int rejected_observations = 0;  // outliers dropped
  int failed_groups = 0;          // degenerate, or inconsistent with < min_cameras left
  // Of the groups that failed as inconsistent: the squared reprojection residuals of
  // their first triangulation (all members) and its degrees of freedom (2n - 3), for the
  // noise estimate: what gates set for less noise than there is throw away.
  double failed_sum_sq_px2 = 0;
  int failed_dof = 0;
  void Clear();
};

class Reconstructor {
 public:
  // Keeps a reference to the rig. Throws CheckError on invalid options.
  Reconstructor(const Rig& rig, const ReconstructorOptions& options);

  // Marker ids come from the groups (invalid for new markers). LM starts at each group's
  // `intersection` (the correspondence's p(M); from the group's rays when that point is
  // not finite or lies behind a camera). `result` is overwritten, its buffers reused.
  void Reconstruct(const FrameSet& frame_set, const CorrespondenceResult& groups,
                   ReconstructionResult* result) const;

  const ReconstructorOptions& options() const { return options_; }
  // The detection noise of the covariances and the reprojection limit (the 3-D tracker's
  // online estimate); > 0.
  void set_sigma_px(double sigma_px) { options_.triangulation.sigma_px = sigma_px; }

 private:
  const Rig& rig_;
  ReconstructorOptions options_;
  std::vector<CameraProjector> projectors_;
};

}  // namespace ocelli
