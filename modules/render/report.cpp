#include "render/report.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <openvdb/version.h>
#include <vtkBase64Utilities.h>
#include <vtkVersion.h>
#include <yaml-cpp/yaml.h>

#include "charts.hpp"
#include "report_html.hpp"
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

std::string writeSweepReport(const fs::path& dir) {
  const fs::path sc = dir / "summary.csv";
  std::ifstream in(sc);
  if (!in) throw std::runtime_error(sc.string() + ": no summary.csv, not a sweep folder");
  std::string line;
  std::getline(in, line);
  const auto header = splitCsvLine(line);
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line))
    if (!line.empty()) rows.push_back(splitCsvLine(line));
  // Swept parameters: the columns between `status` and the first metric (`node.name [unit]`).
  // After the metrics come the case's wall time and the commit, which are neither.
  std::vector<std::size_t> params, metrics;
  for (std::size_t c = 2; c < header.size(); ++c) {
    if (header[c] == "wall_time [s]" || header[c] == "commit") continue;
    const bool metric = header[c].size() > 1 && header[c].back() == ']' &&
                        header[c].find(" [") != std::string::npos;
    if (metric)
      metrics.push_back(c);
    else if (metrics.empty())
      params.push_back(c);
  }
  const fs::path rep = dir / "report";
  fs::create_directories(rep);
  // The bed-quality metrics (Figures 11, 13, 15 (a)) against every numeric parameter.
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
  std::vector<fs::path> charts;
  for (std::size_t pc : params) {
    std::vector<double> xs;
    bool numeric = !rows.empty();
    for (const auto& r : rows) {
      double v = 0;
      numeric = numeric && pc < r.size() && leadingNumber(r[pc], v);
      xs.push_back(v);
    }
    if (!numeric) continue;
    for (std::size_t mc : metrics) {
      const std::string key = header[mc].substr(0, header[mc].find(" ["));
      const std::string mname = key.substr(key.rfind('.') + 1);
      if (std::find(kKeys.begin(), kKeys.end(), mname) == kKeys.end()) continue;
      Series s;
      s.name = key;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        double v = 0;
        if (mc < rows[i].size() && leadingNumber(rows[i][mc], v))
          s.x.push_back(xs[i]), s.y.push_back(v);
      }
      if (s.x.size() < 2) continue;
      // Sort by the parameter.
      std::vector<std::size_t> order(s.x.size());
      for (std::size_t i = 0; i < order.size(); ++i)
        order[i] = i;
      std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s.x[a] < s.x[b]; });
      Series sorted{s.name, {}, {}};
      for (auto i : order)
        sorted.x.push_back(s.x[i]), sorted.y.push_back(s.y[i]);
      ChartSpec spec;
      spec.title = key + " against " + header[pc];
      spec.x_label = header[pc];
      spec.y_label = header[mc];
      spec.series = {sorted};
      spec.points = true;
      auto chart = makeChart(spec);
      std::string file = key + "_vs_" + header[pc] + ".png";
      for (auto& ch : file)
        if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '.' && ch != '_' && ch != '-')
          ch = '_';
      writeChartPng(chart, 900, 560, (rep / file).string());
      charts.push_back(rep / file);
    }
  }
  std::ostringstream o;
  o << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>sweep - powderbed report</title>"
    << kStyle << "</head><body>\n<h1>Sweep: " << html(dir.filename().string()) << "</h1>\n<p>"
    << link(sc, dir, "summary.csv")
    << link(dir / "config.resolved.yaml", dir, "config.resolved.yaml") << "</p>\n<h2>Trends</h2>\n";
  if (charts.empty()) o << "<p>No numeric parameter with bed-quality metrics to plot.</p>\n";
  for (const auto& c : charts)
    o << figure(c, dir);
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
