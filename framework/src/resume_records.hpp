// What a run folder keeps so that `powderbed run --resume` can go on (runner-internal):
// under <run>/resume/, one record per finished node (its metrics, wall time and saved
// outputs) and, once the whole run has finished, its result.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "powderbed/output_file.hpp"

#include "powderbed/module.hpp"
#include "powderbed/runner.hpp"

namespace powderbed::resume_detail {

struct NodeRecord {
  double wall_s = 0.0;
  std::vector<RecordedMetric> metrics;
  struct Output {
    std::string port, type;
    std::filesystem::path file;
  };
  std::vector<Output> outputs;
};

/// Saves the outputs and the metrics of a finished node. False (and nothing saved) when
/// an output's type has no codec; throws std::runtime_error when a file cannot be written.
bool writeNodeRecord(const std::filesystem::path& run_dir, const std::string& node_path,
                     const ModuleRegistry& registry, const MaterialTable& materials,
                     const std::map<std::string, std::shared_ptr<const Product>>& outputs,
                     const std::vector<RecordedMetric>& metrics, double wall_s);
/// The record of a node, if it finished in an earlier try; throws CheckpointError when
/// the record is damaged.
std::optional<NodeRecord> readNodeRecord(const std::filesystem::path& run_dir,
                                         const std::string& node_path);

/// The result of a run that finished (status ok), and reading it back.
void writeRunRecord(const std::filesystem::path& run_dir, const RunResult& r);
std::optional<RunResult> readRunRecord(const std::filesystem::path& run_dir);

/// A run's result as text (status, message, metrics, wall times) and back, exactly: what
/// an MPI rank sends the scheduler. decodeResult throws std::runtime_error.
std::string encodeResult(const RunResult& r);
RunResult decodeResult(const std::string& text);

/// The tab-separated fields of a line of a record (one field for a line without tabs).
std::vector<std::string> splitTabs(const std::string& line);

/// `v` with 17 significant digits: read back, the same double.
std::string exactNumber(double v);

/// Records are written whole or not at all (powderbed/output_file.hpp).
using powderbed::writeFileAtomically;

}  // namespace powderbed::resume_detail
