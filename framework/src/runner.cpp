#include "powderbed/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>

#include "powderbed/cli.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/mpi_sweep.hpp"
#include "powderbed/output_file.hpp"
#include "resume_records.hpp"
#include "sweep_parts.hpp"

namespace powderbed {

namespace fs = std::filesystem;

namespace {

// The entries of a run folder's top level that a run writes: its log(s), resolved
// configuration, metrics, report, sweep summary and cases, resume records, pile cache,
// one folder per node of the pipeline, and files in the middle of an atomic write.
std::vector<std::string> foreignEntries(const fs::path& dir) {
  std::vector<std::string> nodes;
  try {
    const PipelineSpec spec = parsePipeline(loadConfigFile((dir / "config.resolved.yaml").string()),
                                            "config.resolved.yaml");
    for (const auto& n : spec.nodes)
      nodes.push_back(n.name);
  } catch (const std::exception&) {
    // No readable resolved configuration: only the fixed names are the run's.
  }
  auto digitsAfter = [](const std::string& name, const std::string& prefix,
                        const std::string& suffix) {
    if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
      return false;
    const std::string mid = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    return std::all_of(mid.begin(), mid.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  std::vector<std::string> foreign;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    static const char* const kFixed[] = {
        "run.log",         "config.resolved.yaml", "metrics.json", "report.html",
        "report",          "summary.csv",          "resume",       "cache",
        "calibration.csv", "fitted_materials.yaml"};
    const bool ours = std::find(std::begin(kFixed), std::end(kFixed), name) != std::end(kFixed) ||
                      std::find(nodes.begin(), nodes.end(), name) != nodes.end() ||
                      digitsAfter(name, "run.rank", ".log") || digitsAfter(name, "case_", "") ||
                      digitsAfter(name, "eval_", "") ||
                      (name.size() > 5 && name.compare(name.size() - 5, 5, ".part") == 0);
    if (!ours) foreign.push_back(name + (entry.is_directory() ? "/" : ""));
  }
  std::sort(foreign.begin(), foreign.end());
  return foreign;
}

}  // namespace

void prepareRunFolder(const fs::path& dir, bool force) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw RunFolderError("run folder " + dir.string() + " exists and is not a folder");
    if (!fs::is_empty(dir, ec)) {
      if (!force)
        throw RunFolderError("run folder " + dir.string() +
                             " exists and is not empty; choose another --out or add --force");
      // --force clears earlier runs only, never a folder that merely happens to be named
      // (a typo in --out must not wipe a home directory).
      if (!fs::exists(dir / "run.log") && !fs::exists(dir / "config.resolved.yaml"))
        throw RunFolderError("folder " + dir.string() +
                             " is not empty and holds no earlier powderbed run (no run.log or "
                             "config.resolved.yaml); --force will not clear it");
      // Only a run's own files: anything else there (a user's notes, photos) is kept, and
      // the folder is refused rather than cleared around it.
      const std::vector<std::string> foreign = foreignEntries(dir);
      if (!foreign.empty()) {
        std::string list;
        for (std::size_t k = 0; k < foreign.size() && k < 5; ++k)
          list += (k ? ", " : "") + foreign[k];
        if (foreign.size() > 5) list += " and " + std::to_string(foreign.size() - 5) + " more";
        throw RunFolderError("folder " + dir.string() + " holds an earlier run and also " + list +
                             ", which no run wrote; --force clears only a run's own files, so "
                             "it will not clear this folder: move those out or choose another "
                             "--out");
      }
      for (const auto& entry : fs::directory_iterator(dir))
        fs::remove_all(entry.path(), ec);
      if (ec) throw RunFolderError("cannot clear " + dir.string() + ": " + ec.message());
    }
  }
  fs::create_directories(dir, ec);
  if (ec) throw RunFolderError("cannot create run folder " + dir.string() + ": " + ec.message());
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw RunFolderError("run folder " + dir.string() + " cannot be written (" +
                         std::strerror(errno) + "); choose another --out");
}

fs::path defaultRunFolder(const std::string& name, const fs::path& base) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &tm);
  fs::path p = base / (name + "-" + stamp);
  // Two runs in the same second get distinct folders.
  for (int k = 2; fs::exists(p); ++k)
    p = base / (name + "-" + stamp + "-" + std::to_string(k));
  return p;
}

namespace {

using ProductPtr = std::shared_ptr<const Product>;
using PortMap = std::map<std::string, ProductPtr>;

// A repeat's metrics as a table, one row per finished iteration (the layers of a
// multilayer run: packing density, roughness, mean height, bodies kept and lost ...):
// `<run>/<repeat>/iterations.csv`, columns `node.metric [unit]` of the inner nodes in the
// order they were first recorded. Rewritten after every iteration.
void writeIterationTable(const fs::path& file, const std::string& repeat,
                         const std::vector<RecordedMetric>& all, long long done) {
  std::vector<std::pair<std::string, std::string>> cols;  // (node.metric, unit)
  std::vector<std::vector<std::pair<std::size_t, double>>> rows(static_cast<std::size_t>(done));
  for (const auto& m : all) {
    const auto at = splitIterationPath(m.node);
    if (!at || at->repeat != repeat || at->iteration >= done) continue;
    const long long k = at->iteration;
    const std::string key = at->node + "." + m.metric.name;
    std::size_t c = 0;
    while (c < cols.size() && cols[c].first != key)
      ++c;
    if (c == cols.size()) cols.emplace_back(key, m.metric.unit);
    rows[static_cast<std::size_t>(k)].emplace_back(c, m.metric.value);
  }
  std::string csv = "iteration";
  for (const auto& [key, unit] : cols)
    csv += "," + csvField(key + " [" + unit + "]");
  csv += "\n";
  for (std::size_t k = 0; k < rows.size(); ++k) {
    std::vector<std::string> cells(cols.size());
    for (const auto& [c, v] : rows[k]) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.10g", v);
      cells[c] = buf;
    }
    csv += std::to_string(k);
    for (const auto& cell : cells)
      csv += "," + cell;
    csv += "\n";
  }
  fs::create_directories(file.parent_path());
  writeFileAtomically(file, csv);
}

struct NodeFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Bad input found by an iteration that ran apart, said in full by it (with the
// --restart-unfinished hint where a checkpoint was at fault, none for a config error).
struct BadInputApart : CheckpointError {
  using CheckpointError::CheckpointError;
};

constexpr const char* kRestartHint =
    "; to run the unfinished nodes from their start instead, add --restart-unfinished";

struct Frame {
  const std::vector<NodeSpec>* nodes;
  const NodeSpec* repeat;
  const PortMap* repeat_inputs;
  std::map<std::string, PortMap> store;
  const Frame* parent;
};

struct Executor {
  const PipelineSpec& spec;
  const ModuleRegistry& registry;
  RunContext::Shared shared;
  RunResult& result;
  const RunOptions& options;
  // Iterations that ran apart (RunOptions::iteration_farm) are read back: every node
  // from its record, none run.
  bool read_back = false;
  // runRepeatIteration's restore of the outer nodes an iteration reads.
  bool restoring_inputs = false;

  ProductPtr lookup(const PortRef& r, const Frame& f) const {
    if (f.repeat && r.node == f.repeat->name) {
      auto it = f.repeat_inputs->find(r.port);
      return it == f.repeat_inputs->end() ? nullptr : it->second;
    }
    auto it = f.store.find(r.node);
    if (it != f.store.end()) {
      auto p = it->second.find(r.port);
      return p == it->second.end() ? nullptr : p->second;
    }
    return f.parent ? lookup(r, *f.parent) : nullptr;
  }

  // On --resume: a node that finished in an earlier try gets its saved outputs and
  // metrics back instead of running again. False: it has no record (or its record is
  // damaged and the run was asked to start unfinished nodes over).
  bool restore(const NodeSpec& n, const ModuleInfo& info, Frame& f, const std::string& path) {
    std::optional<resume_detail::NodeRecord> rec;
    PortData io;
    try {
      rec = resume_detail::readNodeRecord(shared.run_dir, path);
      if (!rec) return false;
      for (const auto& out : info.outputs) {
        const resume_detail::NodeRecord::Output* o = nullptr;
        for (const auto& x : rec->outputs)
          if (x.port == out.name) o = &x;
        const ProductCodec* c = o ? registry.productCodec(o->type) : nullptr;
        if (!c)
          throw CheckpointError("the resume record of node '" + path + "' has no saved '" +
                                out.name + "' output");
        try {
          io.setOutput(out.name, c->load(o->file, *shared.materials));
        } catch (const CheckpointError&) {
          throw;
        } catch (const std::exception& e) {
          throw CheckpointError(std::string("node '") + path + "' cannot be restored: " + e.what());
        }
      }
    } catch (const CheckpointError& e) {
      if (!shared.restart_unfinished) throw;
      shared.logger->warn(path, std::string(e.what()) + "; running it again");
      return false;
    }
    for (const auto& m : rec->metrics)
      shared.metrics->add(m);
    result.wall_times.emplace_back(path, rec->wall_s);
    shared.logger->info(path, read_back ? "ran apart: outputs and metrics read back"
                              : restoring_inputs
                                  ? "outputs read from its record"
                                  : "finished in an earlier try: outputs and metrics restored");
    f.store[n.name] = io.outputs();
    return true;
  }

  void runModule(const NodeSpec& n, Frame& f, const VariableScope& scope, const fs::path& dir,
                 const std::string& path, int iteration) {
    const ModuleInfo* info = registry.find(n.module);
    std::vector<Diagnostic> errors;
    Params params = resolveParams(info->params, &n.params, scope, n.name, n.mark, errors);
    if (!errors.empty()) throw ConfigError(errors);
    std::unique_ptr<Module> module = info->make(params);
    if ((shared.resume || read_back) && restore(n, *info, f, path)) return;
    if (read_back)
      throw NodeFailure("node '" + path + "' ran apart but left no record to read back");
    PortData io;
    for (const auto& in : n.inputs)
      io.inputs()[in.first] = lookup(in.second, f);
    RunContext ctx(shared, path, dir / n.name, scope, iteration);
    shared.logger->info(path, "running " + n.module);
    const std::size_t metrics_before = shared.metrics->size();
    const auto t0 = std::chrono::steady_clock::now();
    try {
      module->run(ctx, io);
    } catch (const Interrupted&) {
      throw;
    } catch (const CheckpointError&) {
      throw;
    } catch (const ConfigError&) {
      throw;  // an input only the run could see: file:line:key, exit 2
    } catch (const ParamError& e) {
      // The same, found by the module on one of its parameters (a time step the bodies
      // make unstable, a list behind `file`): where that key was set, exit 2.
      throw ConfigError(params.markOf(e.key()), path, e.key(), e.what());
    } catch (const std::exception& e) {
      throw NodeFailure("node '" + path + "' (" + n.module + ") failed: " + e.what());
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.wall_times.emplace_back(path, dt);
    shared.logger->info(path, "done in " + ProgressReporter::formatDuration(dt));
    for (const auto& out : info->outputs) {
      auto it = io.outputs().find(out.name);
      if (it == io.outputs().end() || !it->second)
        throw NodeFailure("node '" + path + "' (" + n.module + ") produced no '" + out.name + "'");
      if (it->second->typeName() != out.types[0])
        throw NodeFailure("node '" + path + "' put a " + it->second->typeName() + " on '" +
                          out.name + "', declared " + out.types[0]);
    }
    // The node's record, for --resume, once its outputs are known good: the outputs
    // (where every type can be saved) and metrics. A record that cannot be written costs a resume
    // only time.
    try {
      auto all = shared.metrics->snapshot();
      std::vector<RecordedMetric> mine(all.begin() + static_cast<std::ptrdiff_t>(metrics_before),
                                       all.end());
      if (!resume_detail::writeNodeRecord(shared.run_dir, path, registry, *shared.materials,
                                          io.outputs(), mine, dt))
        shared.logger->debug(path,
                             "outputs of a type without a codec: the node runs again on "
                             "--resume");
    } catch (const std::exception& e) {
      shared.logger->warn(path, std::string("no resume record: ") + e.what());
    }
    f.store[n.name] = io.outputs();
  }

  // Iteration `it` of repeat `n` on `inputs`: its nodes in <dir>/<repeat>/<kkk>/; returns
  // its outputs.
  PortMap runIteration(const NodeSpec& n, Frame& f, const VariableScope& scope, const fs::path& dir,
                       const PortMap& inputs, long long it, long long count) {
    std::vector<Diagnostic> errors;
    VariableScope is = repeatScope(n, it, count, scope, errors);
    if (!errors.empty()) throw ConfigError(errors);
    char sub[24];
    std::snprintf(sub, sizeof sub, "%03lld", it);
    std::string vars;
    for (const auto& v : n.variables)
      vars += " " + v.key + "=" + std::to_string(is[v.key].value) + " " + siSymbol(is[v.key].dim);
    shared.logger->info(n.name,
                        "iteration " + std::to_string(it + 1) + "/" + std::to_string(count) + vars);
    Frame inner{&n.children, &n, &inputs, {}, &f};
    runFrame(inner, is, dir / n.name / sub, n.name + "[" + std::to_string(it) + "].",
             static_cast<int>(it));
    PortMap outputs;
    for (const auto& out : n.outputs)
      outputs[out.first] = lookup(out.second, inner);
    return outputs;
  }

  void runRepeat(const NodeSpec& n, Frame& f, const VariableScope& scope, const fs::path& dir) {
    std::vector<Diagnostic> errors;
    const long long count = repeatCount(n, scope, errors);
    if (!errors.empty()) throw ConfigError(errors);
    PortMap inputs;
    for (const auto& in : n.inputs)
      inputs[in.first] = lookup(in.second, f);
    // Independent iterations may run apart (over MPI ranks). They are then read back in
    // order, so that metrics and tables are the serial run's, up to the first that did
    // not finish, which stops the run as it would have stopped here.
    std::vector<RunResult> apart;
    if (options.iteration_farm && !f.parent && independentRepeat(n, spec, registry)) {
      apart = options.iteration_farm(n.name, count);
      read_back = true;
    }
    PortMap outputs;
    for (long long it = 0; it < count; ++it) {
      if (read_back) {
        const RunResult& r = apart[static_cast<std::size_t>(it)];
        if (r.status == RunResult::Status::kInterrupted) throw Interrupted{"in a repeat"};
        if (r.status == RunResult::Status::kFailed) {
          if (r.bad_input) throw BadInputApart(r.message);
          throw NodeFailure(r.message);
        }
      }
      outputs = runIteration(n, f, scope, dir, inputs, it, count);
      // Feedback: an output named like an input is that input next time.
      for (auto& in : inputs)
        if (outputs.count(in.first)) in.second = outputs[in.first];
      writeIterationTable(dir / n.name / "iterations.csv", n.name, shared.metrics->snapshot(),
                          it + 1);
    }
    read_back = false;
    f.store[n.name] = outputs;
  }

  void runFrame(Frame& f, const VariableScope& scope, const fs::path& dir,
                const std::string& prefix, int iteration) {
    std::vector<Diagnostic> errors;
    const std::vector<std::size_t> order =
        topologicalOrder(*f.nodes, f.repeat ? f.repeat->name : "", errors);
    if (!errors.empty()) throw ConfigError(errors);
    for (std::size_t i : order) {
      if (stopRequested()) throw Interrupted{"before a node"};
      const NodeSpec& n = (*f.nodes)[i];
      if (n.is_repeat) {
        runRepeat(n, f, scope, dir);
      } else {
        runModule(n, f, scope, dir, prefix + n.name, iteration);
      }
    }
  }
};

RunContext::Shared sharedFor(const PipelineSpec& spec, const RunOptions& options, MetricsSink& sink,
                             MaterialTable& materials) {
  RunContext::Shared shared;
  shared.run_dir = options.run_dir;
  shared.cache_dir = options.cache_dir.empty() ? options.run_dir / "cache" : options.cache_dir;
  shared.logger = options.logger;
  shared.progress = options.progress;
  shared.metrics = &sink;
  shared.materials = &materials;
  shared.seed = spec.seed;
  shared.threads = std::max(1, options.threads);
  shared.resume = options.resume;
  shared.restart_unfinished = options.restart_unfinished;
  shared.top_dir = options.top_dir.empty() ? options.run_dir : options.top_dir;
  return shared;
}

// Runs `body`, recording in `result` how it ended: interrupted; bad input, which is a
// ConfigError only the run could see (file:line:key), a damaged checkpoint or record
// (with the hint to run the unfinished nodes from their start instead) or an iteration
// apart's bad input, said in full by it; or a failure.
template <class F>
void recordFailure(RunResult& result, F&& body) {
  try {
    body();
  } catch (const Interrupted& i) {
    result.status = RunResult::Status::kInterrupted;
    result.message = std::string("interrupted ") + (i.where ? i.where : "");
  } catch (const BadInputApart& e) {
    result.status = RunResult::Status::kFailed;
    result.bad_input = true;
    result.message = e.what();
  } catch (const CheckpointError& e) {
    result.status = RunResult::Status::kFailed;
    result.bad_input = true;
    result.message = std::string(e.what()) + kRestartHint;
  } catch (const ConfigError& e) {
    result.status = RunResult::Status::kFailed;
    result.bad_input = true;
    result.message = e.what();
  } catch (const std::exception& e) {
    result.status = RunResult::Status::kFailed;
    result.message = e.what();
  }
}

const char* statusName(RunResult::Status s) {
  switch (s) {
    case RunResult::Status::kOk:
      return "ok";
    case RunResult::Status::kFailed:
      return "failed";
    case RunResult::Status::kInterrupted:
      return "interrupted";
  }
  return "?";
}

}  // namespace

Json metricsJson(const PipelineSpec& spec, const RunResult& r) {
  Json j = Json::object();
  j["pipeline"] = spec.name;
  j["status"] = statusName(r.status);
  if (!r.message.empty()) j["message"] = r.message;
  j["seed"] = static_cast<long long>(spec.seed);
  j["commit"] = commitString();
  Json& m = j["metrics"];
  m = Json::object();
  for (const auto& rm : r.metrics) {
    Json& entry = m[rm.node][rm.metric.name];
    entry["value"] = rm.metric.value;
    entry["unit"] = rm.metric.unit;
  }
  Json& w = j["wall_time_s"];
  w = Json::object();
  for (const auto& [node, s] : r.wall_times)
    w[node] = s;
  return j;
}

namespace {
void runFinishers(const ModuleRegistry& registry, const RunOptions& options, bool sweep) {
  for (const auto& [name, f] : registry.runFinishers()) {
    try {
      f(options.run_dir, sweep);
    } catch (const std::exception& e) {
      options.logger->warn(name, e.what());
    }
  }
}
}  // namespace

RunResult runPipeline(const PipelineSpec& spec, const ModuleRegistry& registry,
                      const RunOptions& options) {
  RunResult result;
  result.commit = commitString();
  if (options.resume) {
    // A run that finished in an earlier try is done; its files are as they were.
    try {
      if (auto done = resume_detail::readRunRecord(options.run_dir)) {
        options.logger->info("powderbed", "the run had finished in an earlier try");
        return *done;
      }
    } catch (const CheckpointError& e) {
      if (!options.restart_unfinished) {
        result.status = RunResult::Status::kFailed;
        result.bad_input = true;
        result.message = e.what();
        return result;
      }
    }
  }
  std::vector<Diagnostic> errors;
  MaterialTable materials = buildMaterials(spec, errors);
  const VariableScope scope = pipelineVariables(spec, errors);
  if (!errors.empty()) throw ConfigError(errors);
  writeFileAtomically(options.run_dir / "config.resolved.yaml",
                      "# " + spec.name + ": every parameter, defaults filled in\n" +
                          emitYaml(resolvedConfig(spec, registry)));
  MetricsSink sink;
  Executor ex{spec, registry, sharedFor(spec, options, sink, materials), result, options};
  Frame top{&spec.nodes, nullptr, nullptr, {}, nullptr};
  // Bad input only the run could see is said as recordFailure() says it; metrics.json
  // keeps what ran before it.
  recordFailure(result, [&] { ex.runFrame(top, scope, options.run_dir, "", -1); });
  result.metrics = sink.snapshot();
  try {
    writeFileAtomically(options.run_dir / "metrics.json", metricsJson(spec, result).dump() + "\n");
  } catch (const std::exception& e) {
    // A full disk: the run's own failure (if any) stays the first thing said.
    result.message =
        result.message.empty() ? std::string(e.what()) : result.message + "; and " + e.what();
    result.status = RunResult::Status::kFailed;
  }
  if (result.status == RunResult::Status::kOk) {
    try {
      resume_detail::writeRunRecord(options.run_dir, result);
    } catch (const std::exception& e) {
      options.logger->warn("powderbed", std::string("no resume record: ") + e.what());
    }
  }
  runFinishers(registry, options, false);
  return result;
}

namespace {
// The top-level nodes (not the repeat's own) that `repeat` or its nodes read.
std::vector<std::string> outerNodesRead(const NodeSpec& repeat) {
  std::vector<std::string> names;
  auto add = [&](const PortRef& r) {
    if (r.node == repeat.name) return;
    for (const NodeSpec& c : repeat.children)
      if (c.name == r.node) return;
    if (std::find(names.begin(), names.end(), r.node) == names.end()) names.push_back(r.node);
  };
  for (const auto& in : repeat.inputs)
    add(in.second);
  for (const NodeSpec& c : repeat.children)
    for (const auto& in : c.inputs)
      add(in.second);
  return names;
}

bool outputsSavable(const NodeSpec& n, const ModuleRegistry& registry) {
  const ModuleInfo* info = n.is_repeat ? nullptr : registry.find(n.module);
  if (!info) return false;
  for (const auto& out : info->outputs)
    if (!registry.productCodec(out.types[0])) return false;
  return true;
}

const NodeSpec* topNode(const PipelineSpec& spec, const std::string& name) {
  for (const NodeSpec& n : spec.nodes)
    if (n.name == name) return &n;
  return nullptr;
}
}  // namespace

bool independentRepeat(const NodeSpec& repeat, const PipelineSpec& spec,
                       const ModuleRegistry& registry) {
  if (!repeat.is_repeat) return false;
  for (const auto& out : repeat.outputs)
    for (const auto& in : repeat.inputs)
      if (out.first == in.first) return false;
  for (const NodeSpec& c : repeat.children)
    if (!outputsSavable(c, registry)) return false;
  for (const std::string& name : outerNodesRead(repeat)) {
    const NodeSpec* o = topNode(spec, name);
    if (!o || !outputsSavable(*o, registry)) return false;
  }
  return true;
}

const NodeSpec* firstIndependentRepeat(const PipelineSpec& spec, const ModuleRegistry& registry) {
  for (const NodeSpec& n : spec.nodes)
    if (independentRepeat(n, spec, registry)) return &n;
  return nullptr;
}

RunResult runRepeatIteration(const PipelineSpec& spec, const ModuleRegistry& registry,
                             const RunOptions& options, const std::string& repeat, long long k) {
  RunResult result;
  recordFailure(result, [&] {
    const NodeSpec* n = topNode(spec, repeat);
    if (!n || !independentRepeat(*n, spec, registry))
      throw std::runtime_error("'" + repeat + "' is not a repeat whose iterations run apart");
    std::vector<Diagnostic> errors;
    MaterialTable materials = buildMaterials(spec, errors);
    const VariableScope scope = pipelineVariables(spec, errors);
    const long long count = repeatCount(*n, scope, errors);
    if (!errors.empty()) throw ConfigError(errors);
    RunOptions local = options;
    local.iteration_farm = nullptr;
    MetricsSink sink;
    Executor ex{spec, registry, sharedFor(spec, local, sink, materials), result, local};
    Frame top{&spec.nodes, nullptr, nullptr, {}, nullptr};
    // What the iteration reads outside the repeat, as the nodes' records saved it.
    ex.restoring_inputs = true;
    for (const std::string& name : outerNodesRead(*n)) {
      const NodeSpec* o = topNode(spec, name);
      if (!ex.restore(*o, *registry.find(o->module), top, o->name))
        throw CheckpointError("node '" + name + "', which repeat '" + repeat +
                              "' reads, has no resume record in " + options.run_dir.string());
    }
    ex.restoring_inputs = false;
    PortMap inputs;
    for (const auto& in : n->inputs)
      inputs[in.first] = ex.lookup(in.second, top);
    ex.runIteration(*n, top, scope, options.run_dir, inputs, k, count);
  });
  // Rank 0 says this message as it is (BadInputApart), the hint included where it belongs.
  result.metrics.clear();
  result.wall_times.clear();
  return result;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s)
    q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

namespace sweep_detail {

void writeSummary(const fs::path& run_dir, const std::vector<SweepCase>& cases,
                  const std::vector<std::optional<RunResult>>& results) {
  // Columns: case, status, swept keys, then every metric seen in any finished case.
  std::vector<std::pair<std::string, std::string>> metric_cols;  // (node.metric, unit)
  for (const auto& r : results) {
    if (!r) continue;
    for (const auto& m : r->metrics) {
      const std::string key = m.node + "." + m.metric.name;
      bool have = false;
      for (const auto& c : metric_cols)
        have = have || c.first == key;
      if (!have) metric_cols.emplace_back(key, m.metric.unit);
    }
  }
  std::string csv = "case,status";
  for (const auto& [key, text] : cases.front().values)
    csv += "," + csvField(key);
  for (const auto& [key, unit] : metric_cols)
    csv += "," + csvField(key + " [" + unit + "]");
  csv += ",wall_time [s],commit\n";
  for (std::size_t c = 0; c < cases.size(); ++c) {
    if (!results[c]) continue;
    csv += cases[c].name + "," + statusName(results[c]->status);
    for (const auto& kv : cases[c].values)
      csv += "," + csvField(kv.second);
    for (const auto& col : metric_cols) {
      csv += ",";
      for (const auto& m : results[c]->metrics)
        if (m.node + "." + m.metric.name == col.first) {
          char buf[32];
          std::snprintf(buf, sizeof buf, "%.10g", m.metric.value);
          csv += buf;
        }
    }
    // The case's wall time (its nodes', as each last ran) and the build that finished it
    // (a case finished in an earlier try keeps its own; empty where its record has none).
    double wall = 0.0;
    for (const auto& [node, s] : results[c]->wall_times)
      wall += s;
    char buf[32];
    std::snprintf(buf, sizeof buf, ",%.1f,", wall);
    csv += buf + csvField(results[c]->commit) + "\n";
  }
  writeFileAtomically(run_dir / "summary.csv", csv);
}

RunResult runCase(const SweepCase& sc, const ModuleRegistry& registry, const RunOptions& options,
                  int threads, ProgressReporter* progress) {
  const fs::path dir = options.run_dir / sc.name;
  Logger logger;
  logger.setStderrLevel(options.logger->stderrLevel());
  logger.setPrefix(sc.name + " ");
  RunResult r;
  try {
    // On resume a case folder that exists goes on (or is kept, if it had finished).
    if (!options.resume || !fs::exists(dir / "run.log")) prepareRunFolder(dir, false);
    logger.openFile((dir / "run.log").string());
    std::string what;
    for (const auto& kv : sc.values)
      what += " " + kv.first + "=" + kv.second;
    logger.info("sweep", "case" + what);
    ProgressReporter plain(ProgressReporter::Mode::kPlain, &logger);
    ProgressReporter* shown = progress ? progress : &plain;
    // The case's latest progress line, for `powderbed status`.
    shown->setFile((dir / "resume" / "progress").string());
    RunOptions o{dir,
                 threads,
                 &logger,
                 shown,
                 options.cache_dir.empty() ? options.run_dir / "cache" : options.cache_dir,
                 options.resume,
                 options.restart_unfinished,
                 options.top_dir.empty() ? options.run_dir : options.top_dir};
    r = runPipeline(sc.spec, registry, o);
  } catch (const std::exception& e) {
    r.status = RunResult::Status::kFailed;
    r.message = e.what();
  }
  if (r.status != RunResult::Status::kOk) logger.error("sweep", r.message);
  return r;
}

RunResult total(const std::vector<SweepCase>& cases,
                const std::vector<std::optional<RunResult>>& results) {
  RunResult total;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    if (!results[c]) {
      total.status = RunResult::Status::kInterrupted;
      total.message = "interrupted before " + cases[c].name;
      continue;
    }
    total.bad_input = total.bad_input || results[c]->bad_input;
    if (results[c]->status == RunResult::Status::kFailed &&
        total.status != RunResult::Status::kFailed) {
      total.status = RunResult::Status::kFailed;
      total.message = cases[c].name + ": " + results[c]->message;
    } else if (results[c]->status == RunResult::Status::kInterrupted &&
               total.status == RunResult::Status::kOk) {
      total.status = RunResult::Status::kInterrupted;
      total.message = cases[c].name + " was interrupted";
    }
    for (auto m : results[c]->metrics) {
      m.node = cases[c].name + "/" + m.node;
      total.metrics.push_back(std::move(m));
    }
  }
  return total;
}

void writeResolved(const PipelineSpec& spec, const fs::path& run_dir) {
  writeFileAtomically(run_dir / "config.resolved.yaml",
                      "# " + spec.name +
                          " sweep: the file as run (each case has its own resolved config)\n" +
                          emitYaml(spec.root));
}

void finish(const ModuleRegistry& registry, const RunOptions& options) {
  runFinishers(registry, options, true);
}

}  // namespace sweep_detail

namespace sweep_detail {

CasePlan planCases(const std::vector<SweepCase>& cases, const ModuleRegistry& registry,
                   int threads) {
  CasePlan p;
  threads = std::max(1, threads);
  p.workers = std::max(1, std::min<int>(threads, static_cast<int>(cases.size())));
  p.per_case = std::max(1, threads / p.workers);
  // Longest first by the cost hints, as the MPI ranks take them: a sweep of mixed cost
  // then ends on its short cases instead of waiting on a long one started last.
  p.order = caseOrder(cases, registry);
  return p;
}

std::string CasePlan::describe(const std::vector<SweepCase>& cases) const {
  std::string how = std::to_string(cases.size()) + " cases, " + std::to_string(workers) +
                    " at a time, " + std::to_string(per_case) + " thread(s) each";
  bool ordered = true;
  for (std::size_t k = 0; k < order.size(); ++k)
    ordered = ordered && order[k] == k;
  if (!ordered) {
    how += ", longest first by the cost hints:";
    for (std::size_t c : order)
      how += " " + cases[c].name;
  }
  return how;
}

std::vector<std::optional<RunResult>> runCasesOnThreads(const std::vector<SweepCase>& cases,
                                                        const ModuleRegistry& registry,
                                                        const RunOptions& options,
                                                        const CasePlan& plan,
                                                        const CasesDone& on_done) {
  const int workers = plan.workers, per_case = plan.per_case;
  const std::vector<std::size_t>& order = plan.order;
  std::mutex mutex;
  std::vector<std::optional<RunResult>> results(cases.size());
  std::atomic<std::size_t> next{0};
  auto work = [&]() {
    while (true) {
      const std::size_t k = next.fetch_add(1);
      if (k >= cases.size() || stopRequested()) return;
      const std::size_t c = order[k];
      RunResult r =
          runCase(cases[c], registry, options, per_case, workers == 1 ? options.progress : nullptr);
      std::lock_guard<std::mutex> lock(mutex);
      results[c] = std::move(r);
      if (on_done) on_done(results);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w)
    pool.emplace_back(work);
  work();
  for (auto& t : pool)
    t.join();
  return results;
}

}  // namespace sweep_detail

RunResult runSweep(const PipelineSpec& spec, const std::vector<SweepCase>& cases,
                   const ModuleRegistry& registry, const RunOptions& options) {
  const sweep_detail::CasePlan plan = sweep_detail::planCases(cases, registry, options.threads);
  options.logger->info("sweep", plan.describe(cases));
  sweep_detail::writeResolved(spec, options.run_dir);
  const auto results = sweep_detail::runCasesOnThreads(
      cases, registry, options, plan,
      [&](const auto& so_far) { sweep_detail::writeSummary(options.run_dir, cases, so_far); });
  RunResult total = sweep_detail::total(cases, results);
  if (std::any_of(results.begin(), results.end(), [](const auto& r) { return r.has_value(); })) {
    sweep_detail::writeSummary(options.run_dir, cases, results);
    sweep_detail::finish(registry, options);
  }
  return total;
}

}  // namespace powderbed
