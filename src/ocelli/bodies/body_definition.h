// Rigid-body definitions: a name and its markers' centres in the body frame (mm), read
// from and written to a YAML file (docs/bodies.md):
//
//   bodies:
//     - name: wand
//       markers_mm: [[0, 0, 0], [120, 0, 0], [40, 60, 0], [75, -25, 30]]
//       tolerance_mm: 0.5      # optional: how well the design's positions are known
//
// A design is refused at definition when its markers cannot be told apart by their
// distances alone (the identifier, bodies/body_identifier.h, sees only distances):
//   - fewer than 3 markers, or markers closer than two spheres' diameter allow;
//   - collinear (the rotation about the line is not observable);
//   - a self-symmetry: a non-identity permutation of the markers that keeps every
//     pairwise distance within the design threshold (a mirror image counts: distances
//     do not tell a body from its reflection);
//   - too close to another body's pattern: one body's markers fit into the other's
//     with all distances within the threshold.
// Two distances count as equal when they differ by less than
// BodyDesignOptions::distinct_factor * (tolerance of the two designs summed).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ocelli/util/status.h"

namespace ocelli {

struct BodyDefinition {
  std::string name;
  std::vector<Eigen::Vector3d> markers_mm;  // marker centres in the body frame
  // How well the marker positions are known (manufacturing, the sphere's seat), mm; it
  // adds to the noise in the identifier's distance gate and sets the design threshold.
  double tolerance_mm = 0.5;
  bool operator==(const BodyDefinition&) const = default;
};

struct BodyDesignOptions {
  // Distances closer than distinct_factor * (tolerance_a + tolerance_b) are equal.
  double distinct_factor = 3.0;
  // Markers closer than this (centre to centre) are refused: the spheres would merge.
  double min_marker_distance_mm = 10.0;
  // The markers' RMS distance from their best-fit line must reach this.
  double min_off_line_mm = 5.0;
  // Largest design the checks handle (the permutation search is exponential).
  int max_markers = 16;
  std::string Validate() const;
};

// "" if the design is usable alone, else why not ("drone1: markers 0 and 2 can be
// swapped ...").
std::string CheckBodyDesign(const BodyDefinition& body, const BodyDesignOptions& options = {});
// "" if every design is usable and no two are confusable, else why not. Names must be
// unique and non-empty.
std::string CheckBodySet(const std::vector<BodyDefinition>& bodies,
                         const BodyDesignOptions& options = {});

// A permutation of `a`'s markers into `b`'s (injective) that keeps all pairwise distances
// within `threshold_mm`, or empty. `skip_identity`: a != identity (for a self-symmetry,
// a == b).
std::vector<int> FindDistanceEmbedding(const std::vector<Eigen::Vector3d>& a,
                                       const std::vector<Eigen::Vector3d>& b, double threshold_mm,
                                       bool skip_identity);

// Reads and checks (CheckBodySet) a bodies file; errors name file:line and key.
Result<std::vector<BodyDefinition>> ReadBodiesYaml(const std::string& path);
// Writes the file (atomically).
Status WriteBodiesYaml(const std::string& path, const std::vector<BodyDefinition>& bodies);
// The file's text (positions as given: the body frame is the frame they are given in).
std::string BodiesYamlText(const std::vector<BodyDefinition>& bodies);

}  // namespace ocelli
