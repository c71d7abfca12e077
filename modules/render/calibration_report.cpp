// The report of a calibration: its convergence, each target's metric against each fitted
// parameter with the target's band, the table of evaluations and the fitted values.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "charts.hpp"
#include "render/report.hpp"
#include "report_html.hpp"

#include "powderbed/output_file.hpp"

namespace powderbed::render {

namespace fs = std::filesystem;
using namespace html_parts;

std::string writeCalibrationReport(const fs::path& dir) {
  const fs::path csv_path = dir / "calibration.csv";
  std::ifstream in(csv_path);
  if (!in) throw std::runtime_error(csv_path.string() + ": no calibration.csv, not a calibration");
  std::string line;
  std::getline(in, line);
  const auto header = splitCsvLine(line);
  std::vector<std::vector<double>> rows;
  std::vector<std::vector<std::string>> text_rows;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    text_rows.push_back(splitCsvLine(line));
    std::vector<double> r;
    for (const auto& f : text_rows.back()) {
      double v = std::nan("");
      if (!leadingNumber(f, v)) v = std::nan("");
      r.push_back(v);
    }
    rows.push_back(r);
  }
  // Columns: evaluation, stage, parameters "key [unit]", per target four columns
  // "<name> mean|se|target|tolerance", objective, within, wall time, commit.
  auto col = [&](const std::string& name) -> std::size_t {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return c;
    return header.size();
  };
  const std::size_t c_obj = col("objective"), c_within = col("within");
  std::vector<std::size_t> params;
  std::vector<std::string> targets;  // target names (the part before " mean")
  for (std::size_t c = 2; c < header.size() && c < c_obj; ++c) {
    const std::string& h = header[c];
    auto ends = [&](const std::string& suf) {
      return h.size() > suf.size() && h.compare(h.size() - suf.size(), suf.size(), suf) == 0;
    };
    if (ends(" mean"))
      targets.push_back(h.substr(0, h.size() - 5));
    else if (!ends(" se") && !ends(" target") && !ends(" tolerance"))
      params.push_back(c);
  }
  auto value = [&](std::size_t r, std::size_t c) {
    return c < rows[r].size() ? rows[r][c] : std::nan("");
  };

  const fs::path rep = dir / "report";
  fs::create_directories(rep);
  std::vector<fs::path> charts;
  if (!rows.empty() && c_obj < header.size()) {
    Series obj{"objective", {}, {}, true}, best{"best so far", {}, {}};
    double b = HUGE_VAL;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const double f = value(r, c_obj), e = value(r, 0);
      if (!(f > 0.0)) continue;
      b = std::min(b, f);
      obj.x.push_back(e), obj.y.push_back(std::log10(f));
      best.x.push_back(e), best.y.push_back(std::log10(b));
    }
    if (!obj.x.empty()) {
      ChartSpec spec;
      spec.title = "Convergence";
      spec.x_label = "evaluation";
      spec.y_label = "log10 objective (mean of ((metric - target) / tolerance)^2)";
      spec.series = {obj, best};
      const fs::path png = rep / "convergence.png";
      writeChartPng(makeChart(spec), 900, 560, png.string());
      charts.push_back(png);
    }
  }
  // Each target's metric against each parameter: the evaluations' means, and the band
  // target +- tolerance across the parameter's range.
  for (const auto& t : targets) {
    const std::size_t cm = col(t + " mean"), ct = col(t + " target"), ctol = col(t + " tolerance");
    for (std::size_t pc : params) {
      Series ev{"evaluations", {}, {}, true};
      for (std::size_t r = 0; r < rows.size(); ++r)
        if (std::isfinite(value(r, pc)) && std::isfinite(value(r, cm)))
          ev.x.push_back(value(r, pc)), ev.y.push_back(value(r, cm));
      if (ev.x.empty()) continue;
      const auto [lo, hi] = std::minmax_element(ev.x.begin(), ev.x.end());
      const double target = value(0, ct), tol = value(0, ctol);
      Series up{"target + tolerance", {*lo, *hi}, {target + tol, target + tol}};
      Series mid{"target", {*lo, *hi}, {target, target}};
      Series down{"target - tolerance", {*lo, *hi}, {target - tol, target - tol}};
      ChartSpec spec;
      spec.title = t + " against " + header[pc];
      spec.x_label = header[pc];
      spec.y_label = t + " (mean over the replicates)";
      spec.series = {ev, mid, up, down};
      const fs::path png = rep / (safeFileName(t + "_vs_" + header[pc]) + ".png");
      writeChartPng(makeChart(spec), 900, 560, png.string());
      charts.push_back(png);
    }
  }

  // The summary: metrics.json's calibration block.
  std::ostringstream o;
  o << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>calibration - powderbed "
       "report</title>"
    << kStyle << "</head><body>\n<h1>Calibration: " << html(dir.filename().string()) << "</h1>\n<p>"
    << link(csv_path, dir, "calibration.csv")
    << link(dir / "fitted_materials.yaml", dir, "fitted_materials.yaml")
    << link(dir / "metrics.json", dir, "metrics.json")
    << link(dir / "config.resolved.yaml", dir, "config.resolved.yaml") << "</p>\n";
  long long best_eval = -1;
  if (fs::exists(dir / "metrics.json")) {
    const YAML::Node j = YAML::LoadFile((dir / "metrics.json").string());
    const YAML::Node cal = j["calibration"];
    o << "<h2>Result</h2>\n<p>status " << html(j["status"] ? j["status"].as<std::string>() : "?");
    if (j["message"]) o << ": " << html(j["message"].as<std::string>());
    if (cal && cal["stop"]) o << "; stopped: " << html(cal["stop"].as<std::string>());
    o << "</p>\n";
    if (cal && cal["best_evaluation"]) {
      best_eval = cal["best_evaluation"].as<long long>();
      o << "<p>Best: evaluation " << best_eval
        << (cal["within"] && cal["within"].as<bool>() ? " (within every target)"
                                                      : " (closest; not within every target)")
        << ", method " << html(cal["method"].as<std::string>()) << ", "
        << cal["replicates"].as<long long>() << " replicate seed(s) per experiment.</p>\n";
      o << "<table><tr><th>parameter</th><th>fitted</th><th>unit</th><th>bounds</th></tr>\n";
      for (const auto& p : cal["parameters"])
        o << "<tr><td>" << html(p.first.as<std::string>()) << "</td><td>"
          << html(p.second["value"].as<std::string>()) << "</td><td>"
          << html(p.second["unit"].as<std::string>()) << "</td><td>["
          << html(p.second["min"].as<std::string>()) << ", "
          << html(p.second["max"].as<std::string>()) << "]</td></tr>\n";
      o << "</table>\n<table><tr><th>target</th><th>experiment</th><th>value</th><th>tolerance</"
           "th><th>mean</th><th>standard error</th></tr>\n";
      for (const auto& t : cal["targets"])
        o << "<tr><td>" << html(t["metric"].as<std::string>()) << "</td><td>"
          << html(t["experiment"].as<std::string>()) << "</td><td>"
          << html(t["target"].as<std::string>()) << "</td><td>"
          << html(t["tolerance"].as<std::string>()) << "</td><td>"
          << html(t["mean"].as<std::string>()) << "</td><td>" << html(t["se"].as<std::string>())
          << "</td></tr>\n";
      o << "</table>\n";
      // The best evaluation's runs, each with its own report.
      char folder[32];
      std::snprintf(folder, sizeof folder, "eval_%03lld", best_eval);
      std::vector<fs::path> runs;
      if (fs::is_directory(dir / folder))
        for (const auto& e : fs::directory_iterator(dir / folder))
          if (e.is_directory()) runs.push_back(e.path());
      std::sort(runs.begin(), runs.end());
      if (!runs.empty()) {
        o << "<p>The best evaluation's runs: ";
        for (const auto& r : runs)
          o << (fs::exists(r / "report.html")
                    ? link(r / "report.html", dir, fs::relative(r, dir).generic_string())
                    : html(fs::relative(r, dir).generic_string()) + " ");
        o << "</p>\n";
      }
    }
  }
  o << "<h2>Charts</h2>\n";
  for (const auto& c : charts)
    o << figure(c, dir);
  o << "<h2>Evaluations</h2>\n<table><tr>";
  for (const auto& h : header)
    o << "<th>" << html(h) << "</th>";
  o << "</tr>\n";
  for (std::size_t r = 0; r < text_rows.size(); ++r) {
    const bool is_best = !rows[r].empty() && rows[r][0] == static_cast<double>(best_eval);
    const bool within = c_within < rows[r].size() && rows[r][c_within] == 1.0;
    o << "<tr"
      << (is_best  ? " style=\"font-weight:bold\""
          : within ? " style=\"color:#060\""
                   : "")
      << ">";
    for (const auto& v : text_rows[r])
      o << "<td>" << html(v) << "</td>";
    o << "</tr>\n";
  }
  o << "</table>\n<h2>Versions</h2>\n" << versions() << "\n</body></html>\n";
  const fs::path out = dir / "report.html";
  writeFileAtomically(out, o.str());
  return out.string();
}

}  // namespace powderbed::render
