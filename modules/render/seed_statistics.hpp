// A sweep's cases grouped over its seed axis: the cases that differ only in the seed are
// replicates of one setting, and each metric gets its mean and seed-to-seed scatter there
// (the error bars of the sweep report's charts and its seed_statistics.csv).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace powderbed::render {

/// A summary.csv read into its header and rows (cells as written).
struct SummaryTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<std::size_t> params;   ///< swept parameters' columns (between status and metrics)
  std::vector<std::size_t> metrics;  ///< metric columns (`node.name [unit]`)
};

/// Reads `summary.csv` (throws naming the file if it cannot be read).
SummaryTable readSummary(const std::string& csv);

/// The swept column that holds the seed (`pipeline.seed`, or a parameter named `seed`
/// or ending in `.seed`), if the sweep has one.
std::optional<std::size_t> seedColumn(const SummaryTable& t);

/// The replicates of one setting: the values of the swept parameters other than the seed
/// (in the order of `SummaryTable::params` without the seed) and the rows that have them.
struct SeedGroup {
  std::vector<std::string> setting;
  std::vector<std::size_t> rows;
};

/// A group's setting as `name = value, name = value` (the swept parameters but the seed,
/// and but `leave_out` where given: the chart's x axis); empty when nothing is left.
std::string settingLabel(const SummaryTable& t, std::size_t seed_col, const SeedGroup& g,
                         std::optional<std::size_t> leave_out = std::nullopt);

/// The rows with status `ok`, grouped by every swept parameter but `seed_col`, groups in
/// the order of their first row.
std::vector<SeedGroup> groupOverSeeds(const SummaryTable& t, std::size_t seed_col);

/// Sample statistics of one metric over a group's seeds. With one value `sd` and `sem`
/// are NaN (one seed says nothing about the scatter).
struct SeedStats {
  std::size_t n = 0;
  double mean = 0, sd = 0, sem = 0, min = 0, max = 0;
};
SeedStats seedStats(const std::vector<double>& values);

/// The values of metric column `col` in a group's rows (cells that hold no number, a
/// failed case's, are left out).
std::vector<double> groupValues(const SummaryTable& t, const SeedGroup& g, std::size_t col);

/// Writes one row per setting and metric: the setting's parameters, `metric`, `unit`,
/// `n`, `mean`, `sd` (sample standard deviation over the seeds), `sem` (sd / sqrt(n)),
/// `min`, `max`. Returns the number of rows.
std::size_t writeSeedStatistics(const SummaryTable& t, std::size_t seed_col,
                                const std::string& csv);

}  // namespace powderbed::render
