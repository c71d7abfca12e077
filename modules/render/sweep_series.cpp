#include "sweep_series.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "charts.hpp"
#include "report_html.hpp"

#include "powderbed/output_file.hpp"
#include "powderbed/runner.hpp"

namespace powderbed::render {

namespace fs = std::filesystem;
using html_parts::csvNumber;
using html_parts::leadingNumber;
using html_parts::splitCsvLine;

std::optional<CaseSeries> readCaseSeries(const fs::path& csv, const std::string& x,
                                         const std::string& y, int phase) {
  std::ifstream in(csv);
  if (!in) return std::nullopt;
  std::string line;
  std::vector<std::string> header;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') {
      header = splitCsvLine(line);
      break;
    }
  auto find = [&](const std::string& name) -> std::optional<std::size_t> {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == name || header[c].rfind(name + " [", 0) == 0) return c;
    return std::nullopt;
  };
  const auto xc = find(x), yc = find(y), pc = find("phase");
  if (!xc || !yc) return std::nullopt;
  CaseSeries s;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto f = splitCsvLine(line);
    double xv = 0, yv = 0, pv = 0;
    if (*xc >= f.size() || *yc >= f.size() || !leadingNumber(f[*xc], xv) ||
        !leadingNumber(f[*yc], yv))
      continue;
    if (phase >= 0 && pc &&
        (*pc >= f.size() || !leadingNumber(f[*pc], pv) || static_cast<int>(pv) != phase))
      continue;
    if (!s.x.empty() && !(xv > s.x.back())) continue;
    s.x.push_back(xv), s.y.push_back(yv);
  }
  return s;
}

namespace {
// s at x by linear interpolation, x within [s.x.front(), s.x.back()].
double at(const CaseSeries& s, double x) {
  const auto hi = std::lower_bound(s.x.begin(), s.x.end(), x);
  if (hi == s.x.begin()) return s.y.front();
  if (hi == s.x.end()) return s.y.back();
  const std::size_t k = static_cast<std::size_t>(hi - s.x.begin());
  if (*hi == x) return s.y[k];
  const double f = (x - s.x[k - 1]) / (s.x[k] - s.x[k - 1]);
  return s.y[k - 1] + f * (s.y[k] - s.y[k - 1]);
}
}  // namespace

MeanSeries meanOverSeeds(const std::vector<CaseSeries>& seeds) {
  MeanSeries m;
  std::vector<const CaseSeries*> use;
  for (const auto& s : seeds)
    if (!s.x.empty()) use.push_back(&s);
  if (use.empty()) return m;
  m.n = use.size();
  double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto* s : use)
    lo = std::max(lo, s->x.front()), hi = std::min(hi, s->x.back());
  for (double x : use.front()->x) {
    if (x < lo || x > hi) continue;
    double sum = 0;
    std::vector<double> v;
    for (const auto* s : use)
      v.push_back(at(*s, x)), sum += v.back();
    const double mean = sum / static_cast<double>(v.size());
    double ss = 0;
    for (double y : v)
      ss += (y - mean) * (y - mean);
    m.x.push_back(x);
    m.mean.push_back(mean);
    m.sd.push_back(v.size() < 2 ? std::numeric_limits<double>::quiet_NaN()
                                : std::sqrt(ss / static_cast<double>(v.size() - 1)));
  }
  return m;
}

std::vector<fs::path> writeSeriesBySetting(const SummaryTable& t, const fs::path& dir,
                                           const fs::path& rep) {
  std::vector<fs::path> charts;
  const std::size_t seed_col = seedColumn(t).value_or(static_cast<std::size_t>(-1));
  const auto groups = groupOverSeeds(t, seed_col);
  if (groups.empty()) return charts;
  // The node folders of the first case whose timeseries.csv has the recoater's travel.
  std::set<std::string> nodes;
  const fs::path first = dir / t.rows[groups.front().rows.front()][0];
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(first, ec))
    if (e.is_directory() &&
        readCaseSeries(e.path() / "timeseries.csv", "recoater_travel", "force", 1))
      nodes.insert(e.path().filename().string());
  std::vector<std::size_t> swept;  // the columns a setting is made of
  for (std::size_t c : t.params)
    if (c != seed_col) swept.push_back(c);
  auto label = [&](const SeedGroup& g) {
    const std::string s = settingLabel(t, seed_col, g);
    return s.empty() ? std::string("all cases") : s;
  };
  struct Quantity {
    const char* column;
    const char* title;
    const char* axis;
    double scale;
  };
  const Quantity quantities[] = {
      {"force", "roller force (interval mean)", "force [N]", 1.0},
      {"coordination_number", "coordination number (Eq. 19)", "Z [1]", 1.0}};
  for (const auto& node : nodes)
    for (const auto& q : quantities) {
      ChartSpec spec;
      spec.title = node + ": " + q.title + " against travel" +
                   (seed_col != static_cast<std::size_t>(-1) ? ", mean over the seeds" : "");
      spec.x_label = "recoater travel [mm]";
      spec.y_label = q.axis;
      std::ostringstream csv;
      for (std::size_t c : swept)
        csv << csvField(t.header[c]) << ",";
      csv << "recoater_travel [m],n," << q.column << " mean," << q.column << " sd\n";
      for (const auto& g : groups) {
        std::vector<CaseSeries> seeds;
        for (std::size_t r : g.rows)
          if (auto s = readCaseSeries(dir / t.rows[r][0] / node / "timeseries.csv",
                                      "recoater_travel", q.column, 1))
            seeds.push_back(std::move(*s));
        const MeanSeries m = meanOverSeeds(seeds);
        if (m.x.empty()) continue;
        Series line;
        line.name = label(g) + (m.n > 1 ? " (" + std::to_string(m.n) + " seeds)" : "");
        for (std::size_t k = 0; k < m.x.size(); ++k) {
          line.x.push_back(1e3 * m.x[k]), line.y.push_back(q.scale * m.mean[k]);
          for (const auto& v : g.setting)
            csv << csvField(v) << ",";
          csv << csvNumber(m.x[k]) << "," << m.n << "," << csvNumber(m.mean[k]) << ","
              << csvNumber(m.sd[k]) << "\n";
        }
        spec.series.push_back(std::move(line));
      }
      if (spec.series.empty()) continue;
      const std::string stem = html_parts::safeFileName(node + "." + q.column + "_vs_travel");
      writeFileAtomically(rep / (stem + ".csv"), csv.str());
      writeChartPng(makeChart(spec), 900, 560, (rep / (stem + ".png")).string());
      charts.push_back(rep / (stem + ".png"));
    }
  return charts;
}

}  // namespace powderbed::render
