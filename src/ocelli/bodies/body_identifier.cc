#include "ocelli/bodies/body_identifier.h"

#include <algorithm>
#include <cmath>

#include "ocelli/util/check.h"

namespace ocelli {

std::string BodyIdentifierOptions::Validate() const {
  if (!(gate_sigmas > 0)) return "gate_sigmas must be > 0";
  if (!(default_point_sd_mm > 0)) return "default_point_sd_mm must be > 0";
  if (min_markers < 3) return "min_markers must be >= 3";
  if (max_seeds < 1) return "max_seeds must be >= 1";
  return "";
}

BodyIdentifier::BodyIdentifier(const std::vector<BodyDefinition>& bodies,
                               const BodyIdentifierOptions& options)
    : bodies_(bodies), options_(options) {
  const std::string e = options.Validate();
  OCELLI_CHECK_MSG(e.empty(), "BodyIdentifierOptions: " << e);
  double largest = 0, tol = 0;
  for (const BodyDefinition& b : bodies_) {
    Pattern p;
    const int n = static_cast<int>(b.markers_mm.size());
    p.dist.resize(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) p.dist(i, j) = (b.markers_mm[i] - b.markers_mm[j]).norm();
      for (int j = i + 1; j < n; ++j) p.pairs.push_back({p.dist(i, j), i, j});
    }
    std::sort(p.pairs.begin(), p.pairs.end(),
              [](const Pair& a, const Pair& c) { return a.d < c.d; });
    p.extent_mm = p.pairs.empty() ? 0 : p.pairs.back().d;
    largest = std::max(largest, p.extent_mm);
    tol = std::max(tol, b.tolerance_mm);
    patterns_.push_back(std::move(p));
  }
  // A cell holds a whole body's neighbourhood: the 27 cells around a point cover every
  // point within the largest extent (plus gates).
  cell_mm_ = std::max(largest + 4 * tol + 10.0, 1.0);
}

int64_t BodyIdentifier::CellKey(const Eigen::Vector3d& p) const {
  auto c = [&](double v) {
    return static_cast<int64_t>(std::floor(v / cell_mm_)) + (int64_t(1) << 20);
  };
  return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
}

void BodyIdentifier::SetPoints(std::span<const Eigen::Vector3d> points,
                               std::span<const double> sd_mm) {
  OCELLI_CHECK(points.size() == sd_mm.size());
  points_ = points;
  sd_ = sd_mm;
  grid_built_ = false;
  taken_.assign(points.size(), 0);
}

void BodyIdentifier::EnsureGrid() {
  if (grid_built_) return;
  cells_.clear();
  for (int i = 0; i < static_cast<int>(points_.size()); ++i) {
    if (!points_[i].allFinite()) continue;
    cells_.emplace_back(CellKey(points_[i]), i);
  }
  std::sort(cells_.begin(), cells_.end());
  grid_built_ = true;
}

double BodyIdentifier::Sd(int p) const {
  return sd_[p] > 0 ? sd_[p] : options_.default_point_sd_mm;
}

double BodyIdentifier::Gate(int body, int p, int q) const {
  const double a = Sd(p), b = Sd(q);
  return options_.gate_sigmas * std::sqrt(a * a + b * b) + 2 * bodies_[body].tolerance_mm;
}

bool BodyIdentifier::Agrees(int body, int i, int j, int p, int q) const {
  const double d = (points_[p] - points_[q]).norm();
  return std::abs(d - patterns_[body].dist(i, j)) <= Gate(body, p, q);
}

void BodyIdentifier::Neighbours(int p, double radius, const std::vector<char>& used,
                                std::vector<int>* out) const {
  out->clear();
  const Eigen::Vector3d& c = points_[p];
  const double r2 = radius * radius;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const int64_t key = CellKey(c + cell_mm_ * Eigen::Vector3d(dx, dy, dz));
        auto it = std::lower_bound(cells_.begin(), cells_.end(), std::make_pair(key, -1));
        for (; it != cells_.end() && it->first == key; ++it) {
          const int q = it->second;
          if (q == p || used[q]) continue;
          if ((points_[q] - c).squaredNorm() <= r2) out->push_back(q);
        }
      }
    }
  }
  std::sort(out->begin(), out->end());
}

namespace {

double Sse(const Eigen::MatrixXd& dist, std::span<const Eigen::Vector3d> points,
           const std::vector<int>& assign) {
  double s = 0;
  for (size_t i = 0; i < assign.size(); ++i) {
    if (assign[i] < 0) continue;
    for (size_t j = i + 1; j < assign.size(); ++j) {
      if (assign[j] < 0) continue;
      const double e = (points[assign[i]] - points[assign[j]]).norm() - dist(i, j);
      s += e * e;
    }
  }
  return s;
}

}  // namespace

bool BodyIdentifier::Warm(int body, std::span<const int> prior, const std::vector<char>& used,
                          BodyMatch* out) {
  const int n = static_cast<int>(bodies_[body].markers_mm.size());
  if (static_cast<int>(prior.size()) != n) return false;
  std::vector<int>& assign = out->point_of_marker;  // reuses the caller's buffer
  assign.assign(n, -1);
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const int p = prior[i];
    if (p >= 0 && p < static_cast<int>(points_.size()) && !used[p] && points_[p].allFinite()) {
      assign[i] = p;
      ++count;
    }
  }
  // Drop the marker with the most disagreeing distances until all agree.
  while (count >= options_.min_markers) {
    int worst = -1, worst_bad = 0;
    for (int i = 0; i < n; ++i) {
      if (assign[i] < 0) continue;
      int bad = 0;
      for (int j = 0; j < n; ++j) {
        if (j != i && assign[j] >= 0 && !Agrees(body, i, j, assign[i], assign[j])) ++bad;
      }
      if (bad > worst_bad) worst = i, worst_bad = bad;
    }
    if (worst < 0) break;
    assign[worst] = -1;
    --count;
  }
  if (count < options_.min_markers) return false;
  // Missing design markers: a free point near the others whose distances all agree.
  if (count < n) {
    EnsureGrid();
    int anchor = -1;
    for (int i = 0; i < n && anchor < 0; ++i)
      if (assign[i] >= 0) anchor = assign[i];
    Neighbours(anchor, patterns_[body].extent_mm + 4 * bodies_[body].tolerance_mm + 10, used,
               &neighbours_);
    for (int k = 0; k < n; ++k) {
      if (assign[k] >= 0) continue;
      int best = -1;
      double best_e = 0;
      for (int q : neighbours_) {
        if (std::find(assign.begin(), assign.end(), q) != assign.end()) continue;
        bool ok = true;
        double e2 = 0;
        for (int j = 0; j < n && ok; ++j) {
          if (assign[j] < 0) continue;
          ok = Agrees(body, k, j, q, assign[j]);
          const double e = (points_[q] - points_[assign[j]]).norm() - patterns_[body].dist(k, j);
          e2 += e * e;
        }
        if (ok && (best < 0 || e2 < best_e)) best = q, best_e = e2;
      }
      if (best >= 0) {
        assign[k] = best;
        ++count;
      }
    }
  }
  out->n_markers = count;
  out->sse_mm2 = Sse(patterns_[body].dist, points_, assign);
  out->from_prior = true;
  return true;
}

void BodyIdentifier::Grow(int body, int k, const std::vector<int>& candidates,
                          std::vector<int>* assign, std::vector<char>* taken, int n,
                          BodyMatch* best, bool* complete) {
  const int size = static_cast<int>(assign->size());
  if (*complete) return;
  if (k == size) {
    if (n < options_.min_markers) return;
    const double sse = Sse(patterns_[body].dist, points_, *assign);
    if (n > best->n_markers || (n == best->n_markers && sse < best->sse_mm2)) {
      best->point_of_marker = *assign;
      best->n_markers = n;
      best->sse_mm2 = sse;
    }
    if (n == size) *complete = true;
    return;
  }
  if ((*assign)[k] >= 0) return Grow(body, k + 1, candidates, assign, taken, n, best, complete);
  for (int q : candidates) {
    if ((*taken)[q]) continue;
    bool ok = true;
    for (int j = 0; j < size && ok; ++j) {
      if ((*assign)[j] >= 0) ok = Agrees(body, k, j, q, (*assign)[j]);
    }
    if (!ok) continue;
    (*assign)[k] = q;
    (*taken)[q] = 1;
    Grow(body, k + 1, candidates, assign, taken, n + 1, best, complete);
    (*taken)[q] = 0;
    (*assign)[k] = -1;
    if (*complete) return;
  }
  // Marker k missing: only worth it if the rest can still beat the best.
  if (n + (size - k - 1) >= std::max(best->n_markers, options_.min_markers)) {
    Grow(body, k + 1, candidates, assign, taken, n, best, complete);
  }
}

bool BodyIdentifier::Cold(int body, const std::vector<char>& used, BodyMatch* out) {
  const Pattern& pat = patterns_[body];
  const int n = static_cast<int>(bodies_[body].markers_mm.size());
  const double radius = pat.extent_mm + 4 * bodies_[body].tolerance_mm + 10;
  EnsureGrid();
  BodyMatch best;
  bool complete = false;
  std::vector<int> assign(n, -1), candidates;
  last_seeds_ = 0;
  for (const auto& [key, p] : cells_) {
    (void)key;
    if (used[p]) continue;
    Neighbours(p, radius, used, &candidates);
    for (int q : candidates) {
      if (q < p) continue;  // each pair once
      const double d = (points_[p] - points_[q]).norm();
      const double gate = Gate(body, p, q);
      auto lo = std::lower_bound(pat.pairs.begin(), pat.pairs.end(), d - gate,
                                 [](const Pair& a, double v) { return a.d < v; });
      for (auto it = lo; it != pat.pairs.end() && it->d <= d + gate; ++it) {
        for (int flip = 0; flip < 2; ++flip) {
          if (++last_seeds_ > options_.max_seeds) break;
          const int a = flip ? q : p, b = flip ? p : q;
          std::fill(assign.begin(), assign.end(), -1);
          assign[it->i] = a;
          assign[it->j] = b;
          taken_[a] = taken_[b] = 1;
          Grow(body, 0, candidates, &assign, &taken_, 2, &best, &complete);
          // p itself is not among its candidates: it is one of the seed's two.
          taken_[a] = taken_[b] = 0;
          if (complete) break;
        }
        if (complete || last_seeds_ > options_.max_seeds) break;
      }
      if (complete || last_seeds_ > options_.max_seeds) break;
    }
    if (complete || last_seeds_ > options_.max_seeds) break;
  }
  if (best.n_markers < options_.min_markers) return false;
  *out = best;
  out->from_prior = false;
  return true;
}

bool BodyIdentifier::Identify(int body, std::span<const int> prior, std::vector<char>* used,
                              BodyMatch* out) {
  OCELLI_CHECK(body >= 0 && body < num_bodies());
  OCELLI_CHECK(used->size() == points_.size());
  last_seeds_ = 0;
  bool found = Warm(body, prior, *used, out);
  if (!found) found = Cold(body, *used, out);
  if (!found) return false;
  for (int p : out->point_of_marker)
    if (p >= 0) (*used)[p] = 1;
  return true;
}

}  // namespace ocelli
