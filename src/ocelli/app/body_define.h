// `ocelli body define`: a rigid body's design from a recording (its markers' positions in
// one frame of a tracks.csv) or from a scenario's named bodies, added to a bodies file
// (created if missing) after the design checks of bodies/body_definition.h — against the
// file's other bodies too.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/bodies/body_definition.h"
#include "ocelli/util/status.h"

namespace ocelli {

struct BodyDefineOptions {
  std::string from_tracks;       // tracks.csv
  int64_t frame = -1;            // its frame
  std::vector<int64_t> markers;  // the track ids of the body's markers, in design order
  std::string name;
  std::string from_scenario;  // or: builtin:NAME | FILE, every named body
  double tolerance_mm = 0.5;
  std::string out;       // bodies.yaml: appended to, or created
  bool replace = false;  // a body of the same name in `out` is replaced, not refused
};

// The design from a recording: the markers' positions in `frame`, in the body frame whose
// axes are the world's and whose origin is their centroid (the body's pose at that frame
// is then the identity rotation and the centroid).
Result<BodyDefinition> BodyFromTracks(const std::string& tracks_csv, int64_t frame,
                                      const std::vector<int64_t>& markers, const std::string& name,
                                      double tolerance_mm);

// Adds the body (or bodies) to options.out; returns the file's bodies after.
Result<std::vector<BodyDefinition>> DefineBodies(const BodyDefineOptions& options);

}  // namespace ocelli
