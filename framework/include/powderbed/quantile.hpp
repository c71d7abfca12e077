// Sample quantiles, one rule for every module: linear interpolation between the closest
// ranks (numpy's default, Python's statistics.quantiles(method='inclusive')), so the
// median of an even count is the mean of its two middle values, as statistics.median.
#pragma once

#include <vector>

namespace powderbed {

/// The p-quantile (0 <= p <= 1) of `values`; 0 for no value.
double quantile(std::vector<double> values, double p);

}  // namespace powderbed
