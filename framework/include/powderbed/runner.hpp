// Running a validated pipeline: run folders, topological execution, repeat iterations,
// metrics.json, and sweeps with summary.csv.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "powderbed/json.hpp"
#include "powderbed/pipeline.hpp"

namespace powderbed {

/// Bad use of a run folder (exists and is not empty, cannot be created).
class RunFolderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Holds <dir>/resume/lock (an flock, released when the process ends, however it ends)
/// while a run uses the folder, so that a second run or resume of the same folder, or a
/// --force over it, is refused while the first goes on.
class RunFolderLock {
 public:
  /// Takes the lock, creating the file. Throws RunFolderError naming the process that
  /// holds it.
  explicit RunFolderLock(const std::filesystem::path& dir);
  ~RunFolderLock();
  RunFolderLock(const RunFolderLock&) = delete;
  RunFolderLock& operator=(const RunFolderLock&) = delete;
  /// Throws RunFolderError if a live process holds `dir`'s lock; takes nothing.
  static void checkFree(const std::filesystem::path& dir);

 private:
  int fd_ = -1;
};

/// Creates `dir` for a run. A folder that exists and is not empty is refused unless
/// `force` and it holds an earlier run (a run.log or config.resolved.yaml) and nothing
/// else (only the names a run writes: its logs, resolved configuration, metrics, report,
/// summary, cases, resume records, cache and node folders), in which case its contents are
/// removed first.
void prepareRunFolder(const std::filesystem::path& dir, bool force);
/// "runs/<pipeline>-<YYYYmmdd-HHMMSS>" under `base`.
std::filesystem::path defaultRunFolder(const std::string& pipeline_name,
                                       const std::filesystem::path& base = "runs");

struct RunResult {
  enum class Status { kOk, kFailed, kInterrupted };

  Status status = Status::kOk;
  std::string message;  // why it failed or where it stopped
  std::vector<RecordedMetric> metrics;
  std::vector<std::pair<std::string, double>> wall_times;  // node path, seconds
  /// A failure that is the input's fault (a damaged checkpoint): exit code 2, not 1.
  bool bad_input = false;
  /// The build that made it (commitString()); a run finished in an earlier try keeps its
  /// own. Empty: not recorded (records written before it was).
  std::string commit;
};

struct RunOptions {
  std::filesystem::path run_dir;
  int threads = 1;
  Logger* logger = nullptr;
  ProgressReporter* progress = nullptr;
  /// Where modules keep results that other cases may reuse (RunContext::cacheDir());
  /// empty: <run_dir>/cache. A sweep's cases share the sweep's.
  std::filesystem::path cache_dir;
  /// Go on with an interrupted run in run_dir (`powderbed run --resume`): nodes that
  /// finished are restored from their records, a sweep's finished cases are kept, and the
  /// node that was running goes on from its checkpoint (or, with restart_unfinished, from
  /// its start).
  bool resume = false;
  bool restart_unfinished = false;
  /// The folder the user gave (a sweep's or calibration's); empty: run_dir.
  std::filesystem::path top_dir{};
  /// Set by a run over MPI ranks (runPipelineOverRanks): runs iterations 0..count-1 of
  /// the independent repeat `repeat` (independentRepeat) somewhere else, each through
  /// runRepeatIteration, and returns each one's status. Empty: iterations run here, in
  /// turn.
  std::function<std::vector<RunResult>(const std::string& repeat, long long count)>
      iteration_farm{};
};

/// How a run was started, kept in <run>/resume/invocation.txt for `--resume`.
struct Invocation {
  std::string file;               // the pipeline file, absolute
  std::vector<std::string> sets;  // --set overrides, in order
  std::optional<std::uint64_t> seed;
  std::string config_hash;  // of the pipeline as loaded, overrides applied
  std::string cache_dir;    // --cache, absolute; empty: <run>/cache
};
void writeInvocation(const std::filesystem::path& run_dir, const Invocation& inv);
/// The run's own copy of its pipeline as loaded (overrides applied, includes expanded),
/// under <run>/resume/pipeline/ with the pipeline file's name (which names the pipeline
/// when it sets no `pipeline.name`): what a resume reads when the file it was started
/// with is gone, so that a run folder can be moved to another disk or machine.
std::filesystem::path pipelineCopyPath(const std::filesystem::path& run_dir,
                                       const std::string& pipeline_file);
void writePipelineCopy(const std::filesystem::path& run_dir, const std::string& pipeline_file,
                       const std::string& yaml);
/// Throws RunFolderError when the folder holds no run that can be resumed.
Invocation readInvocation(const std::filesystem::path& run_dir);
/// <run>/resume/status: one word, ok, failed or interrupted, for batch scripts that
/// resubmit an interrupted run (docs/cluster.md).
void writeRunStatus(const std::filesystem::path& run_dir, RunResult::Status status);
std::filesystem::path runStatusPath(const std::filesystem::path& run_dir);

/// Runs a pipeline that passed validatePipeline(). Writes config.resolved.yaml and
/// metrics.json (also when a node fails or the run is interrupted).
RunResult runPipeline(const PipelineSpec& spec, const ModuleRegistry& registry,
                      const RunOptions& options);

/// metrics.json content: {"pipeline", "status", "seed", "metrics": {node: {name:
/// {value, unit}}}, "wall_time_s": {node: s}}.
Json metricsJson(const PipelineSpec& spec, const RunResult& result);

/// Runs every case of a sweep in <run_dir>/<case>, `threads` shared among cases run in
/// parallel, and writes summary.csv (rewritten after each finished case). Returns the
/// worst status over the cases.
RunResult runSweep(const PipelineSpec& spec, const std::vector<SweepCase>& cases,
                   const ModuleRegistry& registry, const RunOptions& options);

/// True when the top-level repeat `repeat` has independent iterations that can run
/// apart: no output feeds an input (each iteration reads what iteration 0 reads: a
/// set of replicates, each with its own seed from its node paths), and every output of
/// the nodes it reads and of its own nodes can be saved in a resume record.
bool independentRepeat(const NodeSpec& repeat, const PipelineSpec& spec,
                       const ModuleRegistry& registry);
/// The first independent top-level repeat of `spec`, or null.
const NodeSpec* firstIndependentRepeat(const PipelineSpec& spec, const ModuleRegistry& registry);

/// Runs iteration `k` of the independent repeat named `repeat` of the run in
/// options.run_dir, apart from the rest of the pipeline: the outer nodes it reads are
/// restored from their resume records, its nodes run (or, on --resume, are restored or go
/// on from their checkpoints) in <run_dir>/<repeat>/<kkk>/ and write their records, as
/// the same iteration of a whole run would, bit for bit. The result has the status and
/// message only. Never throws.
RunResult runRepeatIteration(const PipelineSpec& spec, const ModuleRegistry& registry,
                             const RunOptions& options, const std::string& repeat, long long k);

/// One CSV field, quoted if needed.
std::string csvField(const std::string& s);

}  // namespace powderbed
