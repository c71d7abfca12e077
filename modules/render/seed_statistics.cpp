#include "seed_statistics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "report_html.hpp"

#include "powderbed/output_file.hpp"
#include "powderbed/runner.hpp"

namespace powderbed::render {

using html_parts::csvNumber;
using html_parts::leadingNumber;
using html_parts::splitCsvLine;

SummaryTable readSummary(const std::string& csv) {
  std::ifstream in(csv);
  if (!in) throw std::runtime_error(csv + ": no summary.csv, not a sweep folder");
  SummaryTable t;
  std::string line;
  std::getline(in, line);
  t.header = splitCsvLine(line);
  while (std::getline(in, line))
    if (!line.empty()) t.rows.push_back(splitCsvLine(line));
  // Swept parameters: the columns between `status` and the first metric (`node.name [unit]`).
  // After the metrics come the case's wall time and the commit, which are neither.
  for (std::size_t c = 2; c < t.header.size(); ++c) {
    const std::string& h = t.header[c];
    if (h == "wall_time [s]" || h == "commit") continue;
    const bool metric = h.size() > 1 && h.back() == ']' && h.find(" [") != std::string::npos;
    if (metric)
      t.metrics.push_back(c);
    else if (t.metrics.empty())
      t.params.push_back(c);
  }
  return t;
}

std::optional<std::size_t> seedColumn(const SummaryTable& t) {
  for (std::size_t c : t.params) {
    const std::string& h = t.header[c];
    if (h == "seed" || (h.size() > 5 && h.compare(h.size() - 5, 5, ".seed") == 0)) return c;
  }
  return std::nullopt;
}

std::string settingLabel(const SummaryTable& t, std::size_t seed_col, const SeedGroup& g,
                         std::optional<std::size_t> leave_out) {
  std::string label;
  std::size_t i = 0;
  for (std::size_t c : t.params) {
    if (c == seed_col) continue;
    if (c != leave_out) label += (label.empty() ? "" : ", ") + t.header[c] + " = " + g.setting[i];
    ++i;
  }
  return label;
}

std::vector<SeedGroup> groupOverSeeds(const SummaryTable& t, std::size_t seed_col) {
  std::vector<SeedGroup> groups;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    if (row.size() < 2 || row[1] != "ok") continue;
    std::vector<std::string> setting;
    for (std::size_t c : t.params)
      if (c != seed_col) setting.push_back(c < row.size() ? row[c] : "");
    auto g = std::find_if(groups.begin(), groups.end(),
                          [&](const SeedGroup& x) { return x.setting == setting; });
    if (g == groups.end()) g = groups.insert(groups.end(), SeedGroup{setting, {}});
    g->rows.push_back(r);
  }
  return groups;
}

SeedStats seedStats(const std::vector<double>& v) {
  SeedStats s;
  s.n = v.size();
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v)
    sum += x;
  s.mean = sum / static_cast<double>(s.n);
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  if (s.n < 2) {
    s.sd = s.sem = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  double ss = 0;
  for (double x : v)
    ss += (x - s.mean) * (x - s.mean);
  s.sd = std::sqrt(ss / static_cast<double>(s.n - 1));
  s.sem = s.sd / std::sqrt(static_cast<double>(s.n));
  return s;
}

std::vector<double> groupValues(const SummaryTable& t, const SeedGroup& g, std::size_t col) {
  std::vector<double> out;
  for (std::size_t r : g.rows) {
    double v = 0;
    if (col < t.rows[r].size() && leadingNumber(t.rows[r][col], v)) out.push_back(v);
  }
  return out;
}

std::size_t writeSeedStatistics(const SummaryTable& t, std::size_t seed_col,
                                const std::string& csv) {
  std::ostringstream o;
  for (std::size_t c : t.params)
    if (c != seed_col) o << csvField(t.header[c]) << ",";
  o << "metric,unit,n,mean,sd,sem,min,max\n";
  std::size_t n = 0;
  for (const auto& g : groupOverSeeds(t, seed_col))
    for (std::size_t mc : t.metrics) {
      const auto values = groupValues(t, g, mc);
      if (values.empty()) continue;
      const SeedStats s = seedStats(values);
      const std::string& h = t.header[mc];
      const std::size_t bracket = h.find(" [");
      for (const auto& v : g.setting)
        o << csvField(v) << ",";
      o << csvField(h.substr(0, bracket)) << ","
        << csvField(h.substr(bracket + 2, h.size() - bracket - 3)) << "," << s.n << ","
        << csvNumber(s.mean) << "," << csvNumber(s.sd) << "," << csvNumber(s.sem) << ","
        << csvNumber(s.min) << "," << csvNumber(s.max) << "\n";
      ++n;
    }
  writeFileAtomically(csv, o.str());
  return n;
}

}  // namespace powderbed::render
