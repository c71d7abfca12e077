// The module interface, the context a module runs in, and the module registry.
//
// A module is one capability (generator, DEM engine, analyser, renderer, exporter).
// It declares typed input and output ports and its parameters; the framework checks a
// pipeline against those declarations before anything runs. Registration is explicit:
// each module library exposes a register function, and the application calls them
// from one idempotent initialize() (no static-initialiser magic).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "powderbed/expression.hpp"
#include "powderbed/log.hpp"
#include "powderbed/materials.hpp"
#include "powderbed/params.hpp"
#include "powderbed/products.hpp"
#include "powderbed/progress.hpp"

namespace powderbed {

/// A typed port. Inputs may accept several product types; outputs have exactly one.
struct PortSpec {
  std::string name;
  std::vector<std::string> types;
  bool required = true;  // inputs only
  std::string doc;
};

/// The products on a node's ports while it runs.
class PortData {
 public:
  /// The product on an input port, or nullptr if an optional port is unconnected.
  /// Throws std::logic_error if the product is not a T (the graph check prevents it).
  template <class T>
  std::shared_ptr<const T> input(const std::string& port) const {
    auto it = inputs_.find(port);
    if (it == inputs_.end() || !it->second) return nullptr;
    auto p = std::dynamic_pointer_cast<const T>(it->second);
    if (!p) throw std::logic_error("input '" + port + "' holds a " + it->second->typeName());
    return p;
  }
  /// The product on an input port of several accepted types; nullptr if unconnected.
  std::shared_ptr<const Product> anyInput(const std::string& port) const {
    auto it = inputs_.find(port);
    return it == inputs_.end() ? nullptr : it->second;
  }
  /// The bodies on a port that takes particles or a bed (either product carries a
  /// BodyStore); nullptr if an optional port is unconnected.
  const BodyStore* bodiesInput(const std::string& port) const {
    const auto p = anyInput(port);
    if (!p) return nullptr;
    if (auto q = dynamic_cast<const ParticlesProduct*>(p.get())) return &q->bodies;
    if (auto q = dynamic_cast<const BedProduct*>(p.get())) return &q->bodies;
    throw std::logic_error("input '" + port + "' holds a " + p->typeName() + ", not bodies");
  }
  /// The bed on a port that takes a bed or particles; particles come wrapped in a bed with
  /// no contacts and layer 0 (a copy of the bodies), periodic where they were wrapped into
  /// a periodic box. nullptr if an optional port is unconnected.
  std::shared_ptr<const BedProduct> bedInput(const std::string& port) const {
    const auto p = anyInput(port);
    if (!p) return nullptr;
    if (auto q = std::dynamic_pointer_cast<const BedProduct>(p)) return q;
    auto wrapped = std::make_shared<BedProduct>();
    wrapped->bodies = *bodiesInput(port);
    if (auto q = dynamic_cast<const ParticlesProduct*>(p.get())) {
      wrapped->periodic = q->periodic;
      wrapped->domain_min = q->domain_min, wrapped->domain_max = q->domain_max;
    }
    return wrapped;
  }
  /// True if the port holds particles (no contact list), not a bed.
  bool holdsParticles(const std::string& port) const {
    return dynamic_cast<const ParticlesProduct*>(anyInput(port).get()) != nullptr;
  }
  bool hasInput(const std::string& port) const {
    auto it = inputs_.find(port);
    return it != inputs_.end() && it->second != nullptr;
  }
  void setOutput(const std::string& port, std::shared_ptr<const Product> p) {
    outputs_[port] = std::move(p);
  }

  std::map<std::string, std::shared_ptr<const Product>>& inputs() { return inputs_; }
  std::map<std::string, std::shared_ptr<const Product>>& outputs() { return outputs_; }

 private:
  std::map<std::string, std::shared_ptr<const Product>> inputs_, outputs_;
};

/// Metrics collected over a run, each tagged with the node that produced it.
struct RecordedMetric {
  std::string node;  // node path, e.g. "layers[2].stack"
  int iteration = -1;
  Metric metric;
};

/// A node path inside a repeat, "R[k].node", split: the repeat, the iteration, the inner
/// node. Empty for a path that is not of that form (a top-level node).
struct IterationPath {
  std::string repeat;
  long long iteration = 0;
  std::string node;
};
std::optional<IterationPath> splitIterationPath(const std::string& path);

class MetricsSink {
 public:
  void add(RecordedMetric m) {
    std::lock_guard<std::mutex> lock(mutex_);
    metrics_.push_back(std::move(m));
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return metrics_.size();
  }
  std::vector<RecordedMetric> snapshot() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return metrics_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<RecordedMetric> metrics_;
};

/// What a module sees of the run: folders, logging, progress, randomness, threads,
/// materials, iteration variables, and where to put metrics.
class RunContext {
 public:
  struct Shared {
    std::filesystem::path run_dir;
    std::filesystem::path cache_dir;  // see cacheDir()
    Logger* logger = nullptr;
    ProgressReporter* progress = nullptr;
    MetricsSink* metrics = nullptr;
    MaterialTable* materials = nullptr;
    std::uint64_t seed = 1;
    int threads = 1;
    /// `powderbed run --resume`: a module that left a checkpoint in its node folder goes
    /// on from it; with `restart_unfinished` it starts over instead.
    bool resume = false;
    bool restart_unfinished = false;
    /// The folder `powderbed run` was given: the sweep's or calibration's for their runs.
    std::filesystem::path top_dir;
  };

  RunContext(const Shared& shared, std::string node_path, std::filesystem::path node_dir,
             VariableScope variables, int iteration);

  /// The run folder (the case folder inside a sweep).
  const std::filesystem::path& runDir() const { return shared_.run_dir; }
  /// The folder the user started the run in, which `--resume` takes (the sweep's or the
  /// calibration's folder for one of their runs).
  const std::filesystem::path& topDir() const {
    return shared_.top_dir.empty() ? shared_.run_dir : shared_.top_dir;
  }
  /// A folder for results that other cases of the same run may reuse (the settled pile
  /// of the spread module): <run>/cache, shared by all the cases of a sweep. Not
  /// created until used.
  std::filesystem::path cacheDir() const {
    return shared_.cache_dir.empty() ? shared_.run_dir / "cache" : shared_.cache_dir;
  }
  /// This node's own folder, created on first use: <run>/<node> or
  /// <run>/<repeat>/<iteration>/<node>.
  const std::filesystem::path& nodeDir();
  const std::string& nodePath() const { return node_path_; }
  /// 0-based iteration inside a repeat, -1 outside.
  int iteration() const { return iteration_; }
  const VariableScope& variables() const { return variables_; }

  Logger& log() { return *shared_.logger; }
  void info(const std::string& msg) { shared_.logger->info(node_path_, msg); }
  void warn(const std::string& msg) { shared_.logger->warn(node_path_, msg); }
  void debug(const std::string& msg) { shared_.logger->debug(node_path_, msg); }
  ProgressReporter* progress() { return shared_.progress; }

  /// A random stream for this node, seeded from the run seed and the node path, so a
  /// node's numbers do not depend on which other nodes ran before it.
  std::mt19937_64& rng() { return rng_; }
  std::uint64_t seed() const { return shared_.seed; }
  int threads() const { return shared_.threads; }
  MaterialTable& materials() { return *shared_.materials; }

  /// Records a metric (value in SI, unit as an SI symbol, "1" if dimensionless).
  void metric(const std::string& name, double value, const std::string& unit);

  /// True once the user asked the run to stop; long loops check it at step boundaries.
  bool stopRequested() const;
  /// True when this run continues an interrupted one (`powderbed run --resume`) and a
  /// module should take up the checkpoint it left, if any (see resumeCheckpoints()).
  bool resuming() const { return shared_.resume && !shared_.restart_unfinished; }

 private:
  Shared shared_;
  std::string node_path_;
  std::filesystem::path node_dir_;
  bool node_dir_made_ = false;
  VariableScope variables_;
  int iteration_;
  std::mt19937_64 rng_;
};

/// A checkpoint or a finished node's saved outputs that cannot be used (damaged,
/// truncated, or made by other parameters): bad input, exit code 2. The message names the
/// file; `powderbed run --resume DIR --restart-unfinished` starts the node over instead.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Saves and loads one product type, so that `--resume` can restore a finished node's
/// outputs instead of running it again. Loading must give back the same values, bit for
/// bit. `load` throws std::runtime_error naming the file.
struct ProductCodec {
  std::string extension;  // of the file, e.g. ".h5"
  std::function<void(const Product&, const MaterialTable&, const std::filesystem::path&)> save;
  std::function<std::shared_ptr<const Product>(const std::filesystem::path&, MaterialTable&)> load;
};

class Module {
 public:
  virtual ~Module() = default;
  /// Runs once per execution of the node. Throws std::exception on failure (the run
  /// stops with exit code 1) or Interrupted after flushing partial output.
  virtual void run(RunContext& ctx, PortData& io) = 0;
};

/// Builds a module from resolved parameters. Must be cheap (validation calls it) and
/// throw ParamError for invalid combinations of values.
using ModuleFactory = std::function<std::unique_ptr<Module>(const Params&)>;

/// What a node will cost, roughly, for scheduling a sweep's cases longest first: the
/// bodies it brings onto the graph, the simulated time it steps and its time step. A
/// case costs the sum of its nodes' bodies times the sum of their steps (simulated time
/// over time step; a node on an automatic step counts at kNominalTimeStep).
struct CostHint {
  double bodies = 0.0;
  double simulated_time = 0.0;  // s
  double time_step = 0.0;       // s; 0: automatic (not known before the bodies are)
  /// The step a node on an automatic step is counted at: the spec's (Eqs. 15-16).
  static constexpr double kNominalTimeStep = 5e-9;
  /// simulated_time / time_step.
  double steps() const { return simulated_time / (time_step > 0.0 ? time_step : kNominalTimeStep); }
};

/// What validation knows of a product before anything runs: bounds by name (see facts::;
/// a name ending in "_lo" is a lower bound, the others upper bounds), none when nothing
/// is known. A product whose bound is unknown has no entry.
using ProductFacts = std::map<std::string, double>;
/// Facts by port name.
using PortFacts = std::map<std::string, ProductFacts>;
namespace facts {
/// The largest radius [m] a contact sphere (clump member, sphere, fibre node) of the
/// product's bodies may have: what sets the coarsest neighbour cell, so the narrowest
/// periodic box an engine can take.
inline constexpr const char* kMaxContactRadius = "max_contact_radius";
/// Where the bodies lie along x [m]: no body's centre below x_lo or above x_hi.
inline constexpr const char* kXLo = "x_lo";
inline constexpr const char* kXHi = "x_hi";
}  // namespace facts

struct ModuleInfo {
  std::string name;
  std::string summary;
  std::vector<PortSpec> inputs, outputs;
  std::vector<ParamSpec> params;
  ModuleFactory make;
  /// Optional: the node's cost hint from its resolved parameters.
  std::function<CostHint(const Params&)> cost;
  /// Optional: what `validate` can know across nodes. From the node's resolved
  /// parameters and the facts of its connected inputs (by port; an input whose source
  /// knows nothing has an empty entry), the facts of its outputs (by port). Throws
  /// ParamError for inputs its parameters cannot take (a periodic box narrower than the
  /// largest particle it may get needs). Called in the graph's order, once per iteration
  /// inside a repeat, only when every node's own checks passed.
  std::function<PortFacts(const Params&, const PortFacts& inputs)> facts;
};

class ModuleRegistry {
 public:
  /// Registers a module. Registering the same name twice is allowed only for the same
  /// declaration (so initialize() may run more than once); otherwise throws.
  void add(ModuleInfo info);
  const ModuleInfo* find(const std::string& name) const;
  /// All modules, sorted by name.
  std::vector<const ModuleInfo*> all() const;

  /// Work done after a run has written metrics.json (a report, say): called with the run
  /// folder and whether it is a sweep's folder (each sweep case is a run of its own).
  /// A finisher that throws is logged as a warning; the run's status does not change.
  /// Registering the same name again replaces it.
  using RunFinisher = std::function<void(const std::filesystem::path& run_dir, bool sweep)>;
  void addRunFinisher(const std::string& name, RunFinisher f) { finishers_[name] = std::move(f); }
  const std::map<std::string, RunFinisher>& runFinishers() const { return finishers_; }

  /// Extra `powderbed <name> ...` commands a module library provides (the bed viewer,
  /// reports). `run` gets the arguments after the command name and returns the exit code.
  struct Command {
    std::string summary;  // "view BED_FILE [--view V] [--png OUT]   render a saved bed"
    std::function<int(const std::vector<std::string>& args, std::ostream& out, std::ostream& err)>
        run;
  };
  void addCommand(const std::string& name, Command c) { commands_[name] = std::move(c); }
  const std::map<std::string, Command>& commands() const { return commands_; }

  /// How a product type is saved for `--resume` (the bed file module registers beds and
  /// particles; metrics, time series and image lists are built in). nullptr: a node with
  /// an output of this type runs again on resume (it is deterministic, only slower).
  void addProductCodec(const std::string& type, ProductCodec c) { codecs_[type] = std::move(c); }
  const ProductCodec* productCodec(const std::string& type) const;

 private:
  std::map<std::string, ProductCodec> codecs_;
  std::map<std::string, Command> commands_;
  std::map<std::string, ModuleInfo> modules_;
  std::map<std::string, RunFinisher> finishers_;
};

/// Deterministic 64-bit mixing (splitmix64), used to derive per-node seeds.
std::uint64_t mixSeed(std::uint64_t seed, const std::string& salt);

}  // namespace powderbed
