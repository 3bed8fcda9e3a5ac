// What the tracker makes of one frame set: the 3-D markers and the rigid bodies. The
// main stage's output, what the cluster's main hands to its sinks (recorder, control
// app, live stream).
#pragma once

#include <vector>

#include "ocelli/scene/body_pose.h"
#include "ocelli/scene/marker3d.h"

namespace ocelli {

struct TrackedSet {
  std::vector<Marker3d> markers;
  std::vector<BodyPose> bodies;
};

}  // namespace ocelli
