// The parts of a sweep that the threaded runner (runner.cpp) and the MPI one
// (mpi_sweep.cpp) share: one case run in its folder, summary.csv, the total.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "powderbed/mpi_sweep.hpp"
#include "powderbed/runner.hpp"

namespace powderbed::sweep_detail {

/// Runs case `sc` in <run_dir>/<case> with `threads` threads (`progress` null: a plain
/// reporter into the case's log). Never throws: a failure is in the result.
RunResult runCase(const SweepCase& sc, const ModuleRegistry& registry, const RunOptions& options,
                  int threads, ProgressReporter* progress);
/// Called (under a lock) each time a case finishes, with every result so far.
using CasesDone = std::function<void(const std::vector<std::optional<RunResult>>&)>;
/// How a process runs its cases side by side: `threads` shared out among `workers` cases
/// at a time, `per_case` threads each, started longest first (caseOrder()).
struct CasePlan {
  int workers = 1, per_case = 1;
  std::vector<std::size_t> order;
  /// For the log: "N cases, W at a time, T thread(s) each[, longest first ...: names]".
  std::string describe(const std::vector<SweepCase>& cases) const;
};
CasePlan planCases(const std::vector<SweepCase>& cases, const ModuleRegistry& registry,
                   int threads);
/// Runs the cases on threads of this process as `plan` says; a case that did not start
/// (the run was interrupted) has no result.
std::vector<std::optional<RunResult>> runCasesOnThreads(const std::vector<SweepCase>& cases,
                                                        const ModuleRegistry& registry,
                                                        const RunOptions& options,
                                                        const CasePlan& plan,
                                                        const CasesDone& on_done);
/// The same over the ranks of an MPI launch (on threads without one): rank 0 hands the
/// cases out, longest first, and calls on_done; every rank returns every result. Every
/// rank calls it with the same cases.
std::vector<std::optional<RunResult>> runCasesOverRanks(const std::vector<SweepCase>& cases,
                                                        const ModuleRegistry& registry,
                                                        const RunOptions& options,
                                                        const MpiWorld& world,
                                                        const CasesDone& on_done);
/// summary.csv of the cases finished so far (the others have no row).
void writeSummary(const std::filesystem::path& run_dir, const std::vector<SweepCase>& cases,
                  const std::vector<std::optional<RunResult>>& results);
/// The worst status over the cases, and every metric under "<case>/<node>".
RunResult total(const std::vector<SweepCase>& cases,
                const std::vector<std::optional<RunResult>>& results);
/// config.resolved.yaml of the sweep folder.
void writeResolved(const PipelineSpec& spec, const std::filesystem::path& run_dir);
/// The run finishers (the sweep's report).
void finish(const ModuleRegistry& registry, const RunOptions& options);

}  // namespace powderbed::sweep_detail
