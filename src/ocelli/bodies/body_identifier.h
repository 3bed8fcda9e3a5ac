// Finds a rigid body's markers among the 3-D points of one frame set by their distance
// pattern alone (no marker ids), with markers missing as long as min_markers remain and
// other markers and bodies nearby.
//
//   warm: the prior's points (last frame set's markers, by their 3-D track ids) are
//         checked against the design's distances; the consistent ones (>= min_markers)
//         place the body, and a missing design marker is looked for near where that
//         placement puts it.
//   cold: every pair of free points closer than the body's extent whose distance matches
//         a design distance (binary search in the design's sorted distances) seeds a
//         depth-first growth over the remaining design markers, a candidate taken only
//         when its distances to every marker assigned so far agree; the first complete
//         assignment wins, else the one with most markers and the least squared distance
//         error.
// Points come from a uniform grid of cells as large as the largest body, so a query
// looks at the 27 cells around a point.
//
// Gates come from the noise: two points a and b of standard deviations s_a, s_b (per
// point, from their covariances) and a design of tolerance t agree with a design distance
// d when | |a - b| - d | <= gate_sigmas * sqrt(s_a^2 + s_b^2) + 2 t.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ocelli/bodies/body_definition.h"

namespace ocelli {

struct BodyIdentifierOptions {
  // Width of the distance gate in standard deviations of the distance.
  double gate_sigmas = 4.0;
  // The standard deviation of a point without a covariance, mm.
  double default_point_sd_mm = 0.3;
  // Fewest design markers a body is found with (3: the least that fixes a pose).
  int min_markers = 3;
  // Cold search: seeds tried per body before the best partial assignment is taken.
  int max_seeds = 4096;
  std::string Validate() const;
  bool operator==(const BodyIdentifierOptions&) const = default;
};

struct BodyMatch {
  std::vector<int> point_of_marker;  // per design marker: index into the points, or -1
  int n_markers = 0;
  double sse_mm2 = 0;  // sum of squared distance errors over the matched pairs
  bool from_prior = false;
};

class BodyIdentifier {
 public:
  BodyIdentifier(const std::vector<BodyDefinition>& bodies, const BodyIdentifierOptions& options);

  // The frame set's points and their standard deviations (mm; <= 0: the default).
  // Keeps views of both: they must outlive the Identify calls.
  void SetPoints(std::span<const Eigen::Vector3d> points, std::span<const double> sd_mm);
  // Body `body` among the points not yet `used` (marked used when found). `prior`: per
  // design marker a point index or -1 (may be empty). false if not found.
  bool Identify(int body, std::span<const int> prior, std::vector<char>* used, BodyMatch* out);

  int num_bodies() const { return static_cast<int>(bodies_.size()); }
  const BodyDefinition& body(int b) const { return bodies_[b]; }
  // Seeds tried by the last Identify (for the benchmark and tests).
  int last_seeds() const { return last_seeds_; }

 private:
  struct Pair {
    double d;
    int i, j;
  };
  struct Pattern {
    std::vector<Pair> pairs;  // sorted by d
    Eigen::MatrixXd dist;     // design distances
    double extent_mm = 0;     // largest design distance
  };
  double Sd(int p) const;
  double Gate(int body, int p, int q) const;
  bool Agrees(int body, int i, int j, int p, int q) const;
  void Neighbours(int p, double radius, const std::vector<char>& used, std::vector<int>* out) const;
  bool Warm(int body, std::span<const int> prior, const std::vector<char>& used, BodyMatch* out);
  bool Cold(int body, const std::vector<char>& used, BodyMatch* out);
  void Grow(int body, int k, const std::vector<int>& candidates, std::vector<int>* assign,
            std::vector<char>* taken, int n, BodyMatch* best, bool* complete);
  int64_t CellKey(const Eigen::Vector3d& p) const;
  void EnsureGrid();  // the grid is built on first use: a tracked body never needs it

  std::vector<BodyDefinition> bodies_;
  std::vector<Pattern> patterns_;
  BodyIdentifierOptions options_;
  double cell_mm_ = 100;
  std::span<const Eigen::Vector3d> points_;
  std::span<const double> sd_;
  std::vector<std::pair<int64_t, int>> cells_;  // (cell key, point), sorted
  bool grid_built_ = false;
  int last_seeds_ = 0;
  // Scratch.
  std::vector<int> neighbours_;
  std::vector<char> taken_;
};

}  // namespace ocelli
