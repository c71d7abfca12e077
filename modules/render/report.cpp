#include "render/report.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include <openvdb/version.h>
#include <vtkBase64Utilities.h>
#include <vtkVersion.h>
#include <yaml-cpp/yaml.h>

#include "charts.hpp"
#include "report_html.hpp"
#include "seed_statistics.hpp"
#include "sweep_series.hpp"
#include "web_view.hpp"

#include "powderbed/module.hpp"
#include "powderbed/output_file.hpp"

#ifndef POWDERBED_VERSION
#define POWDERBED_VERSION "unknown"
#endif

namespace powderbed::render {

namespace fs = std::filesystem;

using namespace html_parts;

namespace {

// The metrics of a repeat's iterations side by side (the layers of a multilayer run):
// one table per repeat, a row per inner node and metric, a column per iteration, for
// every node recorded as `R[k].node`. The same numbers as `<R>/iterations.csv`.
std::string iterationTables(const YAML::Node& j) {
  if (!j["metrics"] || !j["metrics"].IsMap()) return "";
  struct Table {
    std::vector<std::pair<std::string, std::string>> rows;  // (node.metric, unit)
    std::map<std::pair<std::size_t, long long>, std::string> cells;
    long long iterations = 0;
  };
  std::vector<std::pair<std::string, Table>> tables;
  for (const auto& node : j["metrics"]) {
    const auto at = splitIterationPath(node.first.as<std::string>());
    if (!at) continue;
    const std::string &repeat = at->repeat, &inner = at->node;
    const long long k = at->iteration;
    auto t = std::find_if(tables.begin(), tables.end(),
                          [&](const auto& x) { return x.first == repeat; });
    if (t == tables.end()) t = tables.insert(tables.end(), {repeat, Table{}});
    Table& T = t->second;
    T.iterations = std::max(T.iterations, k + 1);
    for (const auto& m : node.second) {
      const std::string key = inner + "." + m.first.as<std::string>();
      std::size_t r = 0;
      while (r < T.rows.size() && T.rows[r].first != key)
        ++r;
      if (r == T.rows.size())
        T.rows.emplace_back(key, m.second["unit"] ? m.second["unit"].as<std::string>() : "");
      T.cells[{r, k}] = m.second["value"] ? m.second["value"].as<std::string>() : "";
    }
  }
  std::ostringstream o;
  for (const auto& [repeat, T] : tables) {
    o << "<h2>Per iteration: " << html(repeat) << "</h2>\n<p>" << html(repeat)
      << "/iterations.csv has the same table, a row per iteration.</p>\n<table><tr><th>metric</th>"
         "<th>unit</th>";
    for (long long k = 0; k < T.iterations; ++k)
      o << "<th>" << k << "</th>";
    o << "</tr>\n";
    for (std::size_t r = 0; r < T.rows.size(); ++r) {
      o << "<tr><td>" << html(T.rows[r].first) << "</td><td>" << html(T.rows[r].second) << "</td>";
      for (long long k = 0; k < T.iterations; ++k) {
        auto c = T.cells.find({r, k});
        o << "<td>" << (c == T.cells.end() ? "" : html(c->second)) << "</td>";
      }
      o << "</tr>\n";
    }
    o << "</table>\n";
  }
  return o.str();
}

}  // namespace

std::string writeRunReport(const fs::path& run_dir) {
  const fs::path mj = run_dir / "metrics.json";
  if (!fs::exists(mj))
    throw std::runtime_error(mj.string() + ": no metrics.json, not a run folder");
  YAML::Node j;
  try {
    j = YAML::LoadFile(mj.string());
    if (!j.IsMap()) throw std::runtime_error("not a JSON object");
  } catch (const std::exception& e) {
    throw std::runtime_error(mj.string() + ": cannot be read as the run's metrics (" +
                             std::string(e.what()).substr(0, 200) +
                             "); it may be truncated: rerun the pipeline or restore the file");
  }
  std::ostringstream o;
  const std::string name = j["pipeline"] ? j["pipeline"].as<std::string>() : "run";
  o << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" << html(name)
    << " - powderbed report</title>" << kStyle << "</head><body>\n";
  o << "<h1>" << html(name) << "</h1>\n<p>status: <b>"
    << html(j["status"] ? j["status"].as<std::string>() : "?") << "</b>";
  if (j["message"] && !j["message"].as<std::string>().empty())
    o << " (" << html(j["message"].as<std::string>()) << ")";
  if (j["seed"]) o << "; seed " << html(j["seed"].as<std::string>());
  o << "</p>\n<p>" << link(mj, run_dir, "metrics.json")
    << link(run_dir / "config.resolved.yaml", run_dir, "config.resolved.yaml")
    << link(run_dir / "run.log", run_dir, "run.log") << "</p>\n";

  // The run's warnings and errors, as the log has them (a skipped view, an unsettled
  // pile, a lowered thread count): a reader of the page should not need run.log for them.
  {
    std::ifstream log(run_dir / "run.log");
    std::string line, items;
    while (std::getline(log, line))
      if (line.find("] warn ") != std::string::npos || line.find("] error ") != std::string::npos)
        items += "<li>" + html(line) + "</li>\n";
    if (!items.empty()) o << "<h2>Warnings</h2>\n<ul>\n" << items << "</ul>\n";
  }

  o << "<h2>Images</h2>\n";
  auto pngs = filesUnder(run_dir, ".png", {run_dir / "report"});
  // Views before charts, each group in path order.
  std::stable_partition(pngs.begin(), pngs.end(), [](const fs::path& p) {
    return p.filename().string().rfind("view_", 0) == 0;
  });
  if (pngs.empty()) o << "<p>No images (add a <code>render</code> node to the pipeline).</p>\n";
  for (const auto& p : pngs)
    o << figure(p, run_dir);

  // The interactive view of the last bed a render node drew (a repeat's last layer).
  {
    const auto points = filesUnder(run_dir, "/bed_3d.f32");
    if (!points.empty())
      o << webViewHtml(readAll(points.back()),
                       fs::relative(points.back(), run_dir).generic_string());
  }

  o << iterationTables(j);
  o << "<h2>Metrics</h2>\n<table><tr><th>node</th><th>metric</th><th>value</th><th>unit</th></"
       "tr>\n";
  if (j["metrics"])
    for (const auto& node : j["metrics"])
      for (const auto& m : node.second)
        o << "<tr><td>" << html(node.first.as<std::string>()) << "</td><td>"
          << html(m.first.as<std::string>()) << "</td><td>"
          << html(m.second["value"] ? m.second["value"].as<std::string>() : "") << "</td><td>"
          << html(m.second["unit"] ? m.second["unit"].as<std::string>() : "") << "</td></tr>\n";
  o << "</table>\n";
  if (j["wall_time_s"]) {
    o << "<h2>Wall times</h2>\n<table><tr><th>node</th><th>s</th></tr>\n";
    for (const auto& w : j["wall_time_s"])
      o << "<tr><td>" << html(w.first.as<std::string>()) << "</td><td>"
        << html(w.second.as<std::string>()) << "</td></tr>\n";
    o << "</table>\n";
  }
  if (fs::exists(run_dir / "config.resolved.yaml"))
    o << "<h2>Resolved configuration</h2>\n<pre>" << html(readAll(run_dir / "config.resolved.yaml"))
      << "</pre>\n";
  o << "<h2>Versions</h2>\n" << versions() << "\n</body></html>\n";
  const fs::path out = run_dir / "report.html";
  writeFileAtomically(out, o.str());
  return out.string();
}

namespace {

// The bed-quality metrics (Figures 11, 13, 15 (a)) a sweep report charts against every
// numeric parameter.
bool chartedMetric(const std::string& key) {
  static const std::vector<std::string> kKeys = {"packing_density",
                                                 "packing_density_voxel",
                                                 "surface_roughness_um",
                                                 "sa_um",
                                                 "sq_um",
                                                 "coordination_number",
                                                 "porosity_mean",
                                                 "void_count",
                                                 "angle_of_repose_deg",
                                                 "recoater_force_peak",
                                                 "bodies_in_bed"};
  const std::string mname = key.substr(key.rfind('.') + 1);
  return std::find(kKeys.begin(), kKeys.end(), mname) != kKeys.end();
}

std::string chartFile(const std::string& stem) {
  return safeFileName(stem + ".png");
}

// The numbers of column `c` in `rows` (of the table's rows), or nothing if one is not a number.
std::optional<std::vector<double>> numericColumn(const SummaryTable& t,
                                                 const std::vector<std::size_t>& rows,
                                                 std::size_t c) {
  std::vector<double> xs;
  for (std::size_t r : rows) {
    double v = 0;
    if (c >= t.rows[r].size() || !leadingNumber(t.rows[r][c], v)) return std::nullopt;
    xs.push_back(v);
  }
  if (xs.empty()) return std::nullopt;
  return xs;
}

// The axis title of swept column `c`: its name and, when every value in `rows` carries the
// same unit after its number ("10 %", "150 um"), that unit.
std::string axisTitle(const SummaryTable& t, const std::vector<std::size_t>& rows, std::size_t c) {
  std::string unit;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string& cell = t.rows[rows[i]][c];
    char* end = nullptr;
    std::strtod(cell.c_str(), &end);
    std::string u(end);
    u.erase(0, u.find_first_not_of(' '));
    if (i == 0)
      unit = u;
    else if (u != unit)
      return t.header[c];
  }
  return unit.empty() ? t.header[c] : t.header[c] + " [" + unit + "]";
}

Series sortedByX(Series s) {
  std::vector<std::size_t> order(s.x.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return s.x[a] < s.x[b]; });
  Series out{s.name, {}, {}, s.points_only, {}};
  for (auto i : order) {
    out.x.push_back(s.x[i]), out.y.push_back(s.y[i]);
    if (!s.err.empty()) out.err.push_back(s.err[i]);
  }
  return out;
}

// Charts of every charted metric against swept parameter `pc` over the seeds: per setting
// of the other swept parameters a line of the means over the seeds with +-1 sample
// standard deviation as error bars, and each seed's value as a marker.
void seedCharts(const SummaryTable& t, std::size_t seed_col, std::size_t pc, const fs::path& rep,
                std::vector<fs::path>& charts) {
  const auto groups = groupOverSeeds(t, seed_col);
  std::vector<std::size_t> all_rows;
  for (const auto& g : groups)
    all_rows.insert(all_rows.end(), g.rows.begin(), g.rows.end());
  if (!numericColumn(t, all_rows, pc)) return;
  // The position of pc in a group's setting, and the settings of the other parameters.
  std::size_t at = 0;
  for (std::size_t c : t.params)
    if (c != seed_col && c < pc) ++at;
  auto others = [&](const SeedGroup& g) { return settingLabel(t, seed_col, g, pc); };
  for (std::size_t mc : t.metrics) {
    const std::string key = t.header[mc].substr(0, t.header[mc].find(" ["));
    if (!chartedMetric(key)) continue;
    std::vector<std::pair<std::string, Series>> means;  // by the other parameters' setting
    Series seeds;
    seeds.name = "each seed";
    seeds.points_only = true;
    std::size_t most = 0, least = 0;
    for (const auto& g : groups) {
      const auto values = groupValues(t, g, mc);
      if (values.empty()) continue;
      double x = 0;
      leadingNumber(g.setting[at], x);
      const SeedStats s = seedStats(values);
      most = std::max(most, s.n), least = least == 0 ? s.n : std::min(least, s.n);
      const std::string label = others(g);
      auto m =
          std::find_if(means.begin(), means.end(), [&](const auto& p) { return p.first == label; });
      if (m == means.end()) m = means.insert(means.end(), {label, Series{}});
      m->second.x.push_back(x), m->second.y.push_back(s.mean), m->second.err.push_back(s.sd);
      for (double v : values)
        seeds.x.push_back(x), seeds.y.push_back(v);
    }
    if (means.empty() || seeds.x.size() < 2) continue;
    const std::string seeds_text =
        least == most ? std::to_string(most) : std::to_string(least) + "-" + std::to_string(most);
    ChartSpec spec;
    spec.title = key + " against " + t.header[pc] + " (mean +- sd over " + seeds_text + " seeds)";
    spec.x_label = axisTitle(t, all_rows, pc);
    spec.y_label = t.header[mc];
    spec.points = true;
    for (auto& [label, series] : means) {
      series.name = "mean" + (label.empty() ? "" : " (" + label + ")");
      spec.series.push_back(sortedByX(series));
    }
    spec.series.push_back(seeds);
    const std::string file = chartFile(key + "_vs_" + t.header[pc] + "_over_seeds");
    writeChartPng(makeChart(spec), 900, 560, (rep / file).string());
    charts.push_back(rep / file);
  }
}

// The beds side by side (as the spec's Figures 10, 12 and 14): per setting of the swept
// parameters other than the seed, the first finished seed's view, the top view where its
// render node made one. Empty when no case has a rendered view.
std::string bedGallery(const SummaryTable& t, const fs::path& dir) {
  const std::size_t seed_col = seedColumn(t).value_or(static_cast<std::size_t>(-1));
  std::ostringstream o;
  int shown = 0;
  for (const auto& g : groupOverSeeds(t, seed_col)) {
    const fs::path c = dir / t.rows[g.rows.front()][0];
    std::vector<fs::path> views = filesUnder(c, ".png");
    views.erase(std::remove_if(
                    views.begin(), views.end(),
                    [](const fs::path& p) { return p.filename().string().rfind("view_", 0) != 0; }),
                views.end());
    if (views.empty()) continue;
    const auto top = std::find_if(views.begin(), views.end(),
                                  [](const fs::path& p) { return p.filename() == "view_top.png"; });
    const std::string label = settingLabel(t, seed_col, g);
    o << "<h3>" << html(label.empty() ? c.filename().string() : label) << " ("
      << html(c.filename().string()) << ")</h3>\n"
      << figure(top != views.end() ? *top : views.front(), dir);
    ++shown;
  }
  if (shown == 0) return "";
  return "<h2>Beds</h2>\n<p>Per setting, the first seed's bed as its render node drew it (the "
         "top view where there is one; every view is in the case's report).</p>\n" +
         o.str();
}

}  // namespace

std::string writeSweepReport(const fs::path& dir) {
  const fs::path sc = dir / "summary.csv";
  const SummaryTable t = readSummary(sc.string());
  const auto& header = t.header;
  const auto& rows = t.rows;
  const fs::path rep = dir / "report";
  fs::create_directories(rep);
  std::vector<fs::path> charts;
  // With a seed axis the cases of one setting are replicates: their statistics, and charts
  // of the means with seed-to-seed error bars, not of every case in a line.
  const auto seed_col = seedColumn(t);
  if (seed_col) {
    writeSeedStatistics(t, *seed_col, (rep / "seed_statistics.csv").string());
    for (std::size_t pc : t.params)
      if (pc != *seed_col) seedCharts(t, *seed_col, pc, rep, charts);
  }
  // The roller force and coordination number against travel, a line per setting.
  const auto series_charts = writeSeriesBySetting(t, dir, rep);
  charts.insert(charts.end(), series_charts.begin(), series_charts.end());
  std::vector<std::size_t> every_row(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    every_row[i] = i;
  for (std::size_t pc : t.params) {
    if (seed_col) break;
    std::vector<double> xs(rows.size(), 0.0);
    if (const auto col = numericColumn(t, every_row, pc))
      xs = *col;
    else
      continue;
    for (std::size_t mc : t.metrics) {
      const std::string key = header[mc].substr(0, header[mc].find(" ["));
      if (!chartedMetric(key)) continue;
      Series s;
      s.name = key;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        double v = 0;
        if (mc < rows[i].size() && leadingNumber(rows[i][mc], v))
          s.x.push_back(xs[i]), s.y.push_back(v);
      }
      if (s.x.size() < 2) continue;
      ChartSpec spec;
      spec.title = key + " against " + header[pc];
      spec.x_label = axisTitle(t, every_row, pc);
      spec.y_label = header[mc];
      spec.series = {sortedByX(s)};
      spec.points = true;
      const std::string file = chartFile(key + "_vs_" + header[pc]);
      writeChartPng(makeChart(spec), 900, 560, (rep / file).string());
      charts.push_back(rep / file);
    }
  }
  std::ostringstream o;
  o << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>sweep - powderbed report</title>"
    << kStyle << "</head><body>\n<h1>Sweep: " << html(dir.filename().string()) << "</h1>\n<p>"
    << link(sc, dir, "summary.csv")
    << link(dir / "config.resolved.yaml", dir, "config.resolved.yaml")
    << link(rep / "seed_statistics.csv", dir, "seed_statistics.csv") << "</p>\n<h2>Trends</h2>\n";
  if (seed_col)
    o << "<p>The cases that differ only in <code>" << html(header[*seed_col])
      << "</code> are replicates: each chart shows their mean, +-1 sample standard deviation "
         "over the seeds as error bars, and every seed's value as a marker "
         "(seed_statistics.csv: n, mean, sd, standard error, min, max).</p>\n";
  if (charts.empty()) o << "<p>No numeric parameter with bed-quality metrics to plot.</p>\n";
  for (const auto& c : charts)
    o << figure(c, dir);
  o << bedGallery(t, dir);
  o << "<h2>Cases</h2>\n<table><tr>";
  for (const auto& h : header)
    o << "<th>" << html(h) << "</th>";
  o << "<th>report</th></tr>\n";
  for (const auto& r : rows) {
    o << "<tr>";
    for (const auto& v : r)
      o << "<td>" << html(v) << "</td>";
    o << "<td>" << (r.empty() ? "" : link(dir / r[0] / "report.html", dir, "report"))
      << "</td></tr>\n";
  }
  o << "</table>\n<h2>Versions</h2>\n" << versions() << "\n</body></html>\n";
  const fs::path out = dir / "report.html";
  writeFileAtomically(out, o.str());
  return out.string();
}

std::vector<std::string> referencedFiles(const std::string& page) {
  std::vector<std::string> out;
  for (const std::string attr : {"href=\"", "src=\""}) {
    std::size_t pos = 0;
    while ((pos = page.find(attr, pos)) != std::string::npos) {
      pos += attr.size();
      const std::size_t end = page.find('"', pos);
      const std::string v = page.substr(pos, end - pos);
      if (v.rfind("data:", 0) != 0 && v.rfind("http", 0) != 0 && v.rfind("#", 0) != 0)
        out.push_back(v);
      pos = end;
    }
  }
  return out;
}

}  // namespace powderbed::render
