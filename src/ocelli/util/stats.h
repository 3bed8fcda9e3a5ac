// Small statistics every figure in ocelli is reported with.
#pragma once

#include <algorithm>
#include <vector>

namespace ocelli {

// Percentile p in [0, 1] of `values`: the element of rank round(p * (n - 1)) of the
// sorted values (nearest rank, no interpolation); 0 when empty.
inline double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(p * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

}  // namespace ocelli
