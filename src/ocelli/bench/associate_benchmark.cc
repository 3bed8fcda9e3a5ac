#include "ocelli/bench/associate_benchmark.h"

#include <time.h>

#include <cmath>
#include <random>

#include "ocelli/util/check.h"
#include "ocelli/util/random_draws.h"

namespace ocelli {

namespace {

Eigen::MatrixXd RandomScene(int n, const AssociateBenchOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, o.prediction_noise_px);
  std::vector<Eigen::Vector2d> objects, detections;
  for (int m = 0; m < n; ++m) {
    const Eigen::Vector2d p =
        DrawVector2(unit, rng).cwiseProduct(Eigen::Vector2d(o.image_width_px, o.image_height_px));
    objects.push_back(p + DrawVector2(noise, rng));
    if (unit(rng) >= o.miss_rate) detections.push_back(p);
  }
  const int clutter = static_cast<int>(std::lround(o.clutter_rate * n));
  for (int k = 0; k < clutter; ++k) {
    detections.push_back(
        DrawVector2(unit, rng).cwiseProduct(Eigen::Vector2d(o.image_width_px, o.image_height_px)));
  }
  std::shuffle(detections.begin(), detections.end(), rng);
  Eigen::MatrixXd d(detections.size(), objects.size());
  for (int i = 0; i < d.rows(); ++i) {
    for (int j = 0; j < d.cols(); ++j) d(i, j) = (detections[i] - objects[j]).norm();
  }
  return d;
}

// CPU time of the calling thread: the machine is shared (builds, other benchmarks), and
// wall time would charge their work to ours.
double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

double LogLogSlope(const std::vector<double>& x, const std::vector<double>& y) {
  OCELLI_CHECK_EQ(x.size(), y.size());
  OCELLI_CHECK_GE(x.size(), 2u);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (size_t k = 0; k < x.size(); ++k) {
    OCELLI_CHECK(x[k] > 0 && y[k] > 0);
    const double lx = std::log(x[k]), ly = std::log(y[k]);
    sx += lx;
    sy += ly;
    sxx += lx * lx;
    sxy += lx * ly;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

AssociateBenchResult RunAssociateBench(const AssociateBenchOptions& options) {
  OCELLI_CHECK_GE(options.scenes_per_count, 1);
  struct Solver {
    std::string name;
    AssociationMethod method;
    AssociationOptions association;
  };
  std::vector<Solver> solvers;
  for (int g : options.papers_max_goals) {
    AssociationOptions a = options.association;
    a.max_goals = g;
    solvers.push_back(
        {"papers(max_goals=" + std::to_string(g) + ")", AssociationMethod::kPapersSearch, a});
  }
  solvers.push_back({"exact", AssociationMethod::kExact, options.association});
  solvers.push_back({"hungarian", AssociationMethod::kHungarian, options.association});

  AssociateBenchResult result;
  std::vector<std::vector<double>> times(solvers.size());
  std::vector<double> counts;
  std::mt19937_64 rng(options.seed);
  for (int n : options.marker_counts) {
    std::vector<Eigen::MatrixXd> scenes;
    for (int s = 0; s < options.scenes_per_count; ++s)
      scenes.push_back(RandomScene(n, options, rng));
    Associator reference(options.association);
    std::vector<double> optimum;
    for (const auto& d : scenes) optimum.push_back(reference.Hungarian(d).total_reward);
    counts.push_back(n);
    for (size_t k = 0; k < solvers.size(); ++k) {
      Associator associator(solvers[k].association);
      AssociateBenchRow row;
      row.method = solvers[k].name;
      row.markers = n;
      // Whole passes over the scenes until the time budget is spent; the first pass
      // over the scenes also measures quality against Hungarian.
      double nodes = 0, checksum = 0, elapsed = 0;
      int optimal = 0, evaluated = 0;
      int64_t calls = 0;
      const double start = ThreadCpuSeconds();
      do {
        const size_t s = static_cast<size_t>(calls % static_cast<int64_t>(scenes.size()));
        const AssociationResult r = associator.Solve(solvers[k].method, scenes[s]);
        checksum += r.total_reward;
        if (calls < static_cast<int64_t>(scenes.size())) {
          ++evaluated;
          nodes += static_cast<double>(r.nodes_expanded);
          optimal += std::abs(r.total_reward - optimum[s]) <= 1e-9;
          row.budget_exhausted += r.budget_exhausted;
        }
        ++calls;
        // The clock is a system call: read it once per pass over the scenes.
        if (calls % static_cast<int64_t>(scenes.size()) == 0) elapsed = ThreadCpuSeconds() - start;
      } while (elapsed < options.seconds_per_item);
      OCELLI_CHECK(std::isfinite(checksum));  // keeps the calls from being optimised away
      row.scenes = evaluated;
      row.mean_nodes_expanded = nodes / evaluated;
      row.optimal_fraction = static_cast<double>(optimal) / evaluated;
      row.associations_per_s = calls / elapsed;
      row.mean_time_us = 1e6 * elapsed / calls;
      times[k].push_back(row.mean_time_us);
      result.rows.push_back(row);
    }
  }
  for (size_t k = 0; k < solvers.size(); ++k) {
    AssociateBenchMethod m;
    m.method = solvers[k].name;
    m.growth_exponent = counts.size() >= 2 ? LogLogSlope(counts, times[k]) : 0.0;
    result.methods.push_back(m);
  }
  return result;
}

}  // namespace ocelli
