// Measurements behind `ocelli bench associate`: associations per second of the three
// solvers of association.h on random scenes, and how their cost grows with the number
// of markers (the slope of log time against log n).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ocelli/track/association.h"

namespace ocelli {

struct AssociateBenchOptions {
  std::vector<int> marker_counts = {3, 10, 50, 200};
  // Scene: markers uniform in an image of this size (px); the estimated objects are the
  // markers plus N(0, prediction_noise_px) per axis; each marker is missed with
  // miss_rate and clutter_rate * n false detections are added (uniform).
  double image_width_px = 1280;
  double image_height_px = 1024;
  double prediction_noise_px = 2.0;
  double miss_rate = 0.05;
  double clutter_rate = 0.05;
  int scenes_per_count = 32;  // distinct scenes cycled through while timing
  double seconds_per_item = 0.5;
  uint64_t seed = 1;
  AssociationOptions association;                  // C, d_max, node budget
  std::vector<int> papers_max_goals = {10, 1000};  // one papers' row per value
};

struct AssociateBenchRow {
  std::string method;  // "papers(max_goals=10)", "exact", "hungarian"
  int markers = 0;
  double associations_per_s = 0;  // per second of the thread's CPU time
  double mean_time_us = 0;        // thread CPU time per association
  double mean_nodes_expanded = 0;
  double optimal_fraction = 0;  // scenes where the reward equals Hungarian's (1e-9)
  int budget_exhausted = 0;     // scenes that hit AssociationOptions::max_nodes
  int scenes = 0;
};

struct AssociateBenchMethod {
  std::string method;
  double growth_exponent = 0;  // least-squares slope of log(time) vs log(markers)
};

struct AssociateBenchResult {
  std::vector<AssociateBenchRow> rows;
  std::vector<AssociateBenchMethod> methods;
};

AssociateBenchResult RunAssociateBench(const AssociateBenchOptions& options);

// Least-squares slope of log(y) against log(x) (x, y > 0; at least two points).
double LogLogSlope(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace ocelli
