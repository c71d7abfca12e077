// A sweep's time series side by side: per setting of the swept parameters, the mean over
// its seeds of a case series against recoater travel (the roller force and the coordination
// number, as the spec's Figures 11(c, d), 13(c, d) and 15(c, d)), as a chart and a table.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "seed_statistics.hpp"

namespace powderbed::render {

/// One case's series: y against x, x increasing.
struct CaseSeries {
  std::vector<double> x, y;
};

/// Column `y` against column `x` of a node's timeseries.csv (header `name [unit]`, `#`
/// comment lines skipped), only the rows whose `phase` is `phase` when the file has that
/// column and `phase` >= 0; rows whose x does not increase are left out. Nothing if the
/// file or a column is missing.
std::optional<CaseSeries> readCaseSeries(const std::filesystem::path& csv, const std::string& x,
                                         const std::string& y, int phase);

/// The mean of the seeds' series on the first one's x points that lie where every series
/// has data (linear interpolation between each series' points); `sd` is the sample
/// standard deviation there (NaN with one series).
struct MeanSeries {
  std::vector<double> x, mean, sd;
  std::size_t n = 0;  ///< series averaged
};
MeanSeries meanOverSeeds(const std::vector<CaseSeries>& seeds);

/// For every node folder of the cases that holds a timeseries.csv with recoater travel,
/// one chart per series (the interval mean of the roller force, the coordination number)
/// against the travel while spreading, with a line per setting of the swept parameters
/// other than the seed (the seeds averaged), and its table
/// (`<node>.<series>_vs_travel.csv`: the setting, travel, n, mean, sd), in `rep`. Returns
/// the charts written.
std::vector<std::filesystem::path> writeSeriesBySetting(const SummaryTable& t,
                                                        const std::filesystem::path& dir,
                                                        const std::filesystem::path& rep);

}  // namespace powderbed::render
