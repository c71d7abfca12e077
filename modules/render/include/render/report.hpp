// HTML reports: one self-contained page per run (its PNG images embedded, the metrics, the
// resolved config, versions, wall times) and one per sweep comparing the cases (charts of
// the bed-quality metrics against the swept parameters, Figures 11, 13, 15 (a)).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace powderbed::render {

/// Writes <run_dir>/report.html from metrics.json, config.resolved.yaml and every PNG under
/// the folder. Returns its path. Throws std::runtime_error if run_dir holds no run.
std::string writeRunReport(const std::filesystem::path& run_dir);
/// Writes <dir>/report.html (and the charts under <dir>/report/) from summary.csv.
std::string writeSweepReport(const std::filesystem::path& dir);
/// Writes <dir>/report.html (charts under <dir>/report/) of a calibration from its
/// calibration.csv and metrics.json: the convergence, each target's metric against each
/// parameter, the evaluations, the fitted values and the best evaluation's runs.
std::string writeCalibrationReport(const std::filesystem::path& dir);
/// The local files a page links to or embeds by path (href/src that are not data: URIs).
std::vector<std::string> referencedFiles(const std::string& page);

}  // namespace powderbed::render
