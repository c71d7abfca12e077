// The stepping loop the process modules (dem, spread, aor) share: steps in slices of 200
// so that an interrupt is seen within a fraction of a second, progress with an ETA, the
// contention note, and checkpoints. A checkpoint is the engine's whole state (contact
// history included) and the module's loop state (its phase and counters, the time-series
// rows so far, the wall loads summed since the last row, the steps left of the advance it
// stopped in), in <node>/checkpoint.h5, written at a wall-time interval and when the run
// is interrupted; `powderbed run --resume` goes on from it bit for bit.
//
// A module written for it keeps its loop variables in plain numbers that save() puts in
// the loop state and that it reads back on resume, and calls advance() for every batch
// of steps. On resume, the first advance() runs only what the checkpoint had left of its
// batch; a loop whose condition looks at the time must run its body once more while
// resumingInside() is true.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dem/contention_watch.hpp"
#include "dem/engine.hpp"
#include "dem/settle_rule.hpp"
#include "powderbed/module.hpp"
#include "powderbed/progress.hpp"

namespace powderbed::dem {

/// A module's loop state in a checkpoint: named numbers (phase, counters, positions; a
/// double holds every step count exactly) and the time-series rows written so far.
struct LoopState {
  std::vector<std::pair<std::string, double>> values;
  std::vector<std::vector<double>> rows;
  void set(const std::string& name, double v);
  /// Throws CheckpointError when the checkpoint lacks `name`.
  double get(const std::string& name) const;
  /// `fallback` when the checkpoint lacks `name` (a value newer than the checkpoint).
  double get(const std::string& name, double fallback) const;
};

/// A checkpoint taken up on resume.
struct Checkpoint {
  BedProduct bed;  // with the engine's state: build the engine from bed.bodies and it
  LoopState loop;
  std::string file;
  // The driver's own: steps done and expected, steps left of the interrupted advance,
  // the watched wall loads' sums (Engine::loadSums).
  long long done = 0, pending = 0;
  std::uint64_t expected = 0;
  std::vector<double> loads;
};

class StepDriver {
 public:
  /// `module`: the module's name, kept in the checkpoint; `interval_s`: wall-clock
  /// seconds between checkpoints (0: only when the run is interrupted).
  StepDriver(RunContext& ctx, const MaterialTable& mats, std::string module, double interval_s);
  ~StepDriver();
  StepDriver(const StepDriver&) = delete;
  StepDriver& operator=(const StepDriver&) = delete;

  /// On `--resume`, the checkpoint this node left; nullopt when the run is not resuming
  /// or the node left none. Throws CheckpointError naming the file when it is damaged or
  /// was written by another module or node.
  std::optional<Checkpoint> resumeFrom() const;

  /// The node's engine: from `ck` when resuming (it must fit the node's bodies, walls and
  /// time step exactly, else CheckpointError naming the file), else from `bodies` with
  /// `state` (an input bed's or a cached pile's engine state, or null). A periodic box
  /// the bodies do not fit is bad input on `periodic_key`, and so is a dt above the
  /// stable estimate, on `dt`: ParamError, which the runner reports where the node set
  /// that key (file:line:key, exit 2). Any other refusal of the engine's is a
  /// runtime_error with its message.
  std::unique_ptr<Engine> makeEngine(const std::optional<Checkpoint>& ck, BodyStore bodies,
                                     const EngineState* state, const EngineSettings& settings,
                                     const std::vector<WallSpec>& walls,
                                     const std::string& periodic_key = "") const;

  /// Starts driving `eng`. `expected_steps`: for the progress line (setExpected revises
  /// it). `save` fills the module's loop state for a checkpoint (the driver adds its own);
  /// `on_stop` writes what a user should see of an interrupted run (a last series row,
  /// the bed) after the checkpoint is safe; `during` ends the interrupt's message.
  void start(Engine& eng, std::uint64_t expected_steps, std::function<void(LoopState&)> save,
             std::function<void()> on_stop, const char* during);
  /// After start(), on resume: the engine was built from `ck`; its wall loads and the
  /// steps left of the interrupted advance are taken up.
  void resume(const Checkpoint& ck);

  /// Steps `n` (on resume, first what the checkpoint had left of its advance), in slices.
  /// Throws Interrupted, after writing a checkpoint, when a stop was requested.
  void advance(long long n);
  bool resumingInside() const { return pending_.has_value(); }
  /// A settle: batches of `per_output` steps, `record` after each, until `rule` is met
  /// (once `wait` has passed since `t0`, the settle's start) or `rule.max_time` has
  /// passed since `t0`; the outcome is logged with `what`. True when it settled.
  bool settle(const SettleRule& rule, const char* what, long long per_output, double t0,
              double wait, const std::function<void()>& record);
  /// Writes the bed of `eng` now to <node>/bed_NNNN.h5 (NNNN: `index`, four digits); also
  /// before start().
  void snapshot(const Engine& eng, int index) const;
  /// Writes the engine's last good state to <node>/last_good.h5 and returns the error to
  /// throw for `e`: its message and where the state went.
  std::runtime_error lastGood(const EngineError& e);
  /// Steps run by this node (across tries).
  long long doneSteps() const { return done_; }
  /// Counts `steps` as done already (a settled pile taken from the cache).
  void setDone(long long steps);
  void setExpected(std::uint64_t steps);
  Progress& progress() { return *progress_; }

  /// Writes a checkpoint now (atomically: a kill during the write keeps the previous).
  void checkpoint(long long left_of_advance);
  /// The node has finished: its checkpoint is removed.
  void finish();

 private:
  RunContext& ctx_;
  const MaterialTable& mats_;
  std::string module_;
  double interval_s_;
  Engine* eng_ = nullptr;
  std::unique_ptr<Progress> progress_;
  std::function<void(LoopState&)> save_;
  std::function<void()> on_stop_;
  const char* during_ = "";
  ContentionWatch watch_;
  long long done_ = 0;
  std::uint64_t expected_ = 0;
  std::optional<long long> pending_;
  std::chrono::steady_clock::time_point last_checkpoint_;
};

/// Appends `row` to the series' columns and to `csv` (10 significant digits).
void appendRow(TimeSeriesProduct& series, std::ostream& csv, const std::vector<double>& row);
/// The sentence for a time-series row that cannot be written (a full disk).
std::string seriesWriteError();

/// A time series' rows (the loop state keeps rows; the product keeps columns).
std::vector<std::vector<double>> seriesRows(const TimeSeriesProduct& series);

/// The `checkpoint_interval` parameter the process modules share.
ParamSpec checkpointIntervalParam();

/// What `validate` can check of a periodic axis (ModuleInfo::facts): the neighbour search
/// needs 2 cells of the coarsest level across it, each the largest contact sphere's
/// diameter plus the skin. Throws ParamError on `key` when `length` along `axis` is
/// under that for the largest contact sphere the incoming powder may hold
/// (facts::kMaxContactRadius of `in`; nothing when it is unknown). `skin`: the set skin,
/// 0 for auto (a lower bound).
void checkPeriodicLength(const ProductFacts& in, double length, char axis, double skin,
                         const std::string& key);
/// The facts of input `port` (none when it is unconnected or its source knows nothing).
ProductFacts inputFacts(const PortFacts& in, const std::string& port);
/// What still holds of bodies a process module has moved: their size, not where they lie.
ProductFacts movedBodies(const ProductFacts& before);

}  // namespace powderbed::dem
