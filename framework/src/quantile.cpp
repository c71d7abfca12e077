#include "powderbed/quantile.hpp"

#include <algorithm>
#include <cstddef>

namespace powderbed {

double quantile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double at = std::clamp(p, 0.0, 1.0) * static_cast<double>(values.size() - 1);
  const auto k = static_cast<std::size_t>(at);
  if (k + 1 >= values.size()) return values.back();
  return values[k] + (at - static_cast<double>(k)) * (values[k + 1] - values[k]);
}

}  // namespace powderbed
