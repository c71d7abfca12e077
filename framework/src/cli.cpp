#include "powderbed/cli.hpp"

#include "powderbed_commit.h"

#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstdlib>

#include <boost/program_options.hpp>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>

#include "cli_args.hpp"
#include "powderbed/calibrator.hpp"
#include "powderbed/core_budget.hpp"
#include "powderbed/interrupt.hpp"
#include "powderbed/mpi_sweep.hpp"
#include "powderbed/runner.hpp"
#include "run_status.hpp"
#include "sweep_expand.hpp"

#ifndef POWDERBED_VERSION
#define POWDERBED_VERSION "0.0.0"
#endif

namespace powderbed {

const char* commitString() {
  return POWDERBED_GIT_COMMIT;
}

const char* versionString() {
  return POWDERBED_VERSION;
}

namespace po = boost::program_options;

namespace {

const char* kUsage =
    "usage: powderbed <command> [options]\n"
    "\n"
    "commands:\n"
    "  run FILE        run a pipeline (a sweep, a calibration) into a run folder\n"
    "  validate FILE   check a pipeline without running it\n"
    "  modules [NAME]  list modules with their ports and documented parameters\n"
    "  config --default MODULE\n"
    "                  print a complete, commented node section for MODULE\n"
    "  status RUN_DIR  where a run or a sweep stands: each case done, running, interrupted\n"
    "\n"
    "  --version       print the version\n"
    "  --help          this text; 'powderbed <command> --help' for a command\n"
    "\n"
    "exit codes: 0 success, 1 the run failed or was interrupted, 2 bad input\n";

// FNV-1a of the pipeline as loaded (overrides applied): a resumed run must be the same.
std::string configHash(const ConfigNode& root) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : emitYaml(root)) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[20];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

struct Loaded {
  PipelineSpec spec;
  std::vector<SweepCase> cases;
};

void printDiagnostics(const ConfigError& e, std::ostream& err) {
  for (const auto& d : e.diagnostics())
    err << d.str() << "\n";
}

// Loads, applies overrides and validates. Throws ConfigError with every problem.
Loaded load(const std::string& file, const std::vector<std::string>& sets,
            const std::optional<std::uint64_t>& seed, const ModuleRegistry& registry) {
  ConfigNode root = loadConfigFile(file);
  expandMaterialIncludes(root);  // so that --set materials.NAME.key finds included ones
  std::vector<Diagnostic> errors;
  for (std::size_t i = 0; i < sets.size(); ++i) {
    const std::string source = "--set " + sets[i];
    try {
      auto [key, value] = parseAssignment(sets[i], source);
      applyOverride(root, key, value, {source, 0, 0});
    } catch (const ConfigError& e) {
      errors.insert(errors.end(), e.diagnostics().begin(), e.diagnostics().end());
    }
  }
  if (seed)
    applyOverride(root, "pipeline.seed", ConfigNode::scalar(std::to_string(*seed)),
                  {"--seed", 0, 0});
  if (!errors.empty()) throw ConfigError(errors);
  Loaded l;
  l.spec = parsePipeline(root, file);
  l.cases = expandSweepCases(l.spec, errors);
  if (!errors.empty()) {
    // Bad sweep keys, what is wrong with the pipeline itself, and what is wrong in the
    // cases that did expand (a bad value on another axis): all of it at once.
    std::set<std::string> seen;
    for (const auto& d : errors)
      seen.insert(d.str());
    for (auto& d : validatePipeline(l.spec, registry))
      if (seen.insert(d.str()).second) errors.push_back(std::move(d));
    for (const auto& c : l.cases)
      for (auto& d : validatePipeline(c.spec, registry))
        if (seen.insert(d.str()).second) {
          d.message += " (" + c.name + ")";
          errors.push_back(std::move(d));
        }
    throw ConfigError(errors);
  }
  if (l.spec.calibrate) {
    errors = validatePipeline(l.spec, registry);
    for (auto& d : validateCalibration(l.spec, registry))
      errors.push_back(std::move(d));
  } else if (l.cases.empty()) {
    errors = validatePipeline(l.spec, registry);
  } else {
    std::set<std::string> seen;
    for (const auto& c : l.cases)
      for (auto& d : validatePipeline(c.spec, registry)) {
        if (!seen.insert(d.str()).second) continue;
        d.message += " (" + c.name + ")";
        errors.push_back(std::move(d));
      }
  }
  if (!errors.empty()) throw ConfigError(errors);
  return l;
}

int cmdRun(const std::vector<std::string>& args, const ModuleRegistry& registry, std::ostream& out,
           std::ostream& err) {
  po::options_description opts("powderbed run FILE [options]");
  std::string out_dir, log_level = "info";
  std::vector<std::string> sets;
  int threads = 0;
  std::string seed_text;
  std::string resume_dir, cache_text;
  opts.add_options()("help,h", "this text")("out,o", po::value(&out_dir),
                                            "run folder (default runs/<pipeline>-<timestamp>)")(
      "resume", po::value(&resume_dir),
      "go on with the interrupted run in this folder: finished nodes and sweep cases are "
      "kept, the running node goes on from its checkpoint (no FILE, --set or --seed)")(
      "restart-unfinished",
      "with --resume: start the unfinished node over instead of using its checkpoint")(
      "set,s", po::value(&sets)->composing(),
      "override a value: node.param=VALUE, VARIABLE=VALUE, node.repeat=N (repeatable)")(
      "threads,j", po::value(&threads),
      "threads (default and most: the cores this process may use)")(
      "seed", po::value(&seed_text), "random seed (overrides pipeline.seed)")(
      "force", "reuse a non-empty run folder (its contents are removed)")(
      "cache", po::value(&cache_text),
      "the folder for results the cases may share, the settled piles (default DIR/cache): "
      "give two runs on the same powder the same one")("log-level", po::value(&log_level),
                                                       "trace, debug, info, warn, error or off");
  std::string file;
  const po::variables_map vm = cli_detail::parseArgs(args, opts, "file", file);
  if (vm.count("help")) {
    out << opts << "\n";
    return kExitOk;
  }
  const bool resuming = vm.count("resume") > 0;
  if (resuming) {
    for (const char* o : {"out", "set", "seed", "force", "cache"})
      if (vm.count(o)) {
        err << "powderbed run: --resume takes the run's own pipeline and settings; --" << o
            << " cannot be given with it\n";
        return kExitBadInput;
      }
    if (!file.empty()) {
      err << "powderbed run: --resume takes the pipeline file the run was started with; leave "
             "out '"
          << file << "'\n";
      return kExitBadInput;
    }
    if (resume_dir.empty()) {
      err << "powderbed run: --resume needs the run folder\n";
      return kExitBadInput;
    }
  } else if (vm.count("restart-unfinished")) {
    err << "powderbed run: --restart-unfinished goes with --resume DIR\n";
    return kExitBadInput;
  }
  Invocation invocation;
  std::string resumed_from_copy;  // the pipeline file that is gone, if the copy is read
  if (resuming) {
    try {
      invocation = readInvocation(resume_dir);
    } catch (const RunFolderError& e) {
      err << "powderbed run: " << e.what() << "\n";
      return kExitBadInput;
    }
    file = invocation.file;
    sets = invocation.sets;
    cache_text = invocation.cache_dir;
    // A moved run folder (another disk, another machine) resumes from its own copy of the
    // pipeline, which has the overrides applied already; the hash below still checks it.
    std::error_code ec;
    const auto copy = pipelineCopyPath(resume_dir, file);
    if (!std::filesystem::exists(file, ec) && std::filesystem::is_regular_file(copy, ec)) {
      resumed_from_copy = file;
      file = copy.string();
      sets.clear();
    }
  }
  if (file.empty()) {
    err << "powderbed run: missing the pipeline FILE\n" << opts << "\n";
    return kExitBadInput;
  }
  const LogLevel level = parseLogLevel(log_level);
  if (vm.count("cache") && cache_text.empty()) {
    err << "powderbed run: --cache needs a folder (leave it out for the run folder's cache/)\n";
    return kExitBadInput;
  }
  if (!cache_text.empty()) {
    std::error_code ec;
    cache_text = std::filesystem::absolute(cache_text, ec).lexically_normal().string();
    // Made now, so that a folder that cannot be is bad input before any node runs, not a
    // failure when the first pile is saved.
    std::filesystem::create_directories(cache_text, ec);
    if (ec || !std::filesystem::is_directory(cache_text)) {
      err << "powderbed run: --cache " << cache_text << " cannot be made a folder ("
          << (ec ? ec.message() : std::string("a file of that name is in the way")) << ")\n";
      return kExitBadInput;
    }
  }
  if (vm.count("out") && out_dir.empty()) {
    err << "powderbed run: --out needs a folder (leave it out for runs/<pipeline>-<time>)\n";
    return kExitBadInput;
  }
  // A seed is a whole number from 0 to 2^64 - 1; "-1" must not wrap around.
  std::uint64_t seed = 0;
  if (vm.count("seed")) {
    const bool digits = !seed_text.empty() && seed_text.size() <= 20 &&
                        seed_text.find_first_not_of("0123456789") == std::string::npos;
    errno = 0;
    if (digits) seed = std::strtoull(seed_text.c_str(), nullptr, 10);
    if (!digits || errno == ERANGE) {
      err << "powderbed run: --seed must be a whole number from 0 to 18446744073709551615, not '"
          << seed_text.substr(0, 40) << "'\n";
      return kExitBadInput;
    }
  }
  if (vm.count("threads") && threads < 1) {
    err << "powderbed run: --threads must be >= 1\n";
    return kExitBadInput;
  }
  // Never more threads than the cores this process may use: the extra ones would only
  // wait for each other at every step's barriers.
  const CoreBudget cores = coreBudget();
  const int asked = threads;
  if (threads == 0 || threads > cores.usable) threads = cores.usable;

  Loaded l;
  const std::optional<std::uint64_t> seed_opt = resuming ? invocation.seed
                                                : vm.count("seed")
                                                    ? std::optional<std::uint64_t>(seed)
                                                    : std::nullopt;
  try {
    l = load(file, sets, seed_opt, registry);
  } catch (const ConfigError& e) {
    printDiagnostics(e, err);
    return kExitBadInput;
  }
  const std::string config_hash = configHash(l.spec.root);
  if (resuming && config_hash != invocation.config_hash) {
    err << "powderbed run: " << file << " has changed since the run in " << resume_dir
        << " began; a resumed run must be the same pipeline (start a new run instead)\n";
    return kExitBadInput;
  }
  // Under mpirun every rank gets here; rank 0 makes the run folder, the others wait.
  const MpiWorld world = mpiWorld();
  const std::filesystem::path dir = mpiBroadcast(
      resuming          ? resume_dir
      : out_dir.empty() ? (world.rank == 0 ? defaultRunFolder(l.spec.name).string() : "")
                        : out_dir);
  std::string folder_error;
  std::unique_ptr<RunFolderLock> folder_lock;  // held for the whole run (rank 0)
  if (world.rank == 0) {
    try {
      // A folder another run is using is neither resumed nor cleared by --force.
      if (std::filesystem::is_directory(dir)) RunFolderLock::checkFree(dir);
      if (resuming) folder_lock = std::make_unique<RunFolderLock>(dir);
    } catch (const std::exception& e) {
      folder_error = e.what();
    }
  }
  if (folder_error.empty() && !resuming && world.rank == 0) {
    try {
      prepareRunFolder(dir, vm.count("force") > 0);
      folder_lock = std::make_unique<RunFolderLock>(dir);
      std::error_code ec;
      writeInvocation(dir, {std::filesystem::absolute(file, ec).string(), sets, seed_opt,
                            config_hash, cache_text});
      writePipelineCopy(dir, std::filesystem::absolute(file, ec).string(), emitYaml(l.spec.root));
    } catch (const std::exception& e) {
      folder_error = e.what();
    }
  }
  folder_error = mpiBroadcast(folder_error);
  if (!folder_error.empty()) {
    if (world.rank == 0) err << "powderbed run: " << folder_error << "\n";
    return kExitBadInput;
  }

  Logger logger;
  logger.setStderrLevel(level);
  if (world.active()) logger.setPrefix("[rank " + std::to_string(world.rank) + "] ");
  logger.openFile((dir / (world.rank == 0 ? std::string("run.log")
                                          : "run.rank" + std::to_string(world.rank) + ".log"))
                      .string());
  const bool tty = isatty(2) && level <= LogLevel::kInfo;
  ProgressReporter progress(
      tty ? ProgressReporter::Mode::kTerminal : ProgressReporter::Mode::kPlain, &logger);
  logger.setStderrHook([](void* p) { static_cast<ProgressReporter*>(p)->clearLine(); }, &progress);
  // The latest progress line, for `powderbed status` (a sweep's cases keep their own).
  if (world.rank == 0) progress.setFile((dir / "resume" / "progress").string());
  installInterruptHandlers();
  // The status says interrupted from the signal on, whatever cuts the flush after it short.
  struct StatusOnSignal {
    explicit StatusOnSignal(const std::string& path) { setInterruptStatusFile(path); }
    ~StatusOnSignal() { setInterruptStatusFile(""); }
  } status_on_signal(world.rank == 0 ? runStatusPath(dir).string() : std::string());
  logger.info("powderbed", std::string("version ") + versionString() + " (" + commitString() +
                               "), pipeline " + l.spec.name + ", seed " +
                               std::to_string(l.spec.seed) + ", " + std::to_string(threads) +
                               " thread(s), output in " + dir.string());
  logger.info("powderbed", "threads: " + std::to_string(threads) + " of " + cores.describe());
  if (asked > threads)
    logger.warn("powderbed", "--threads " + std::to_string(asked) + " is more than the " +
                                 cores.describe() + " this process may use; running " +
                                 std::to_string(threads));
  if (resuming) logger.info("powderbed", "resuming the run in " + dir.string());
  if (!resumed_from_copy.empty())
    logger.info("powderbed",
                resumed_from_copy + " is gone; the pipeline is the run's own copy, " + file);
  RunOptions o{dir,
               threads,
               &logger,
               &progress,
               std::filesystem::path(cache_text),
               resuming,
               vm.count("restart-unfinished") > 0};
  const NodeSpec* apart = world.active() && l.cases.empty() && !l.spec.calibrate
                              ? firstIndependentRepeat(l.spec, registry)
                              : nullptr;
  if (apart) {
    logger.info("powderbed", "MPI: " + std::to_string(world.size) + " ranks, this is rank " +
                                 std::to_string(world.rank) + "; the iterations of repeat '" +
                                 apart->name + "' run over the ranks");
  } else if (world.active() && l.cases.empty() && !l.spec.calibrate) {
    // One pipeline is one process's work: rank 0 runs it.
    if (world.rank != 0) {
      logger.info("powderbed", "a pipeline without a sweep runs on rank 0 only");
      return kExitOk;
    }
    logger.warn("powderbed",
                "mpirun with a pipeline that has no sweep and no independent "
                "repeat: rank 0 runs it, " +
                    std::to_string(world.size - 1) + " rank(s) have nothing to do");
  }
  if (world.active() && !l.cases.empty())
    logger.info("powderbed", "MPI: " + std::to_string(world.size) + " ranks, this is rank " +
                                 std::to_string(world.rank));
  RunResult r;
  try {
    r = l.spec.calibrate  ? runCalibration(l.spec, registry, o, world)
        : apart           ? runPipelineOverRanks(l.spec, registry, o, world)
        : l.cases.empty() ? runPipeline(l.spec, registry, o)
        : world.active()  ? runSweepOverRanks(l.spec, l.cases, registry, o, world)
                          : runSweep(l.spec, l.cases, registry, o);
  } catch (const ConfigError& e) {
    printDiagnostics(e, err);
    return kExitBadInput;
  }
  progress.clearLine();
  if (world.rank == 0) {
    try {
      writeRunStatus(dir, r.status);
    } catch (const std::exception& e) {
      logger.warn("powderbed", e.what());
    }
  }
  // mpirun ends the whole job as soon as one rank exits with a non-zero code (an
  // interrupted or failed run), so no rank may exit before rank 0 has written the status.
  // (Without a sweep, a calibration or an independent repeat the other ranks have gone.)
  if (world.active() && (apart || !l.cases.empty() || l.spec.calibrate)) mpiBarrier();
  switch (r.status) {
    case RunResult::Status::kOk:
      logger.info("powderbed", "finished; results in " + dir.string());
      return kExitOk;
    case RunResult::Status::kInterrupted:
      logger.warn("powderbed", r.message + "; what was written is in " + dir.string());
      return kExitRunFailed;
    case RunResult::Status::kFailed:
      logger.error("powderbed", r.message + "; partial output is in " + dir.string());
      if (r.bad_input) {
        err << "powderbed run: " << r.message << "\n";
        return kExitBadInput;
      }
      return kExitRunFailed;
  }
  return kExitRunFailed;
}

int cmdValidate(const std::vector<std::string>& args, const ModuleRegistry& registry,
                std::ostream& out, std::ostream& err) {
  po::options_description opts("powderbed validate FILE [options]");
  std::vector<std::string> sets;
  opts.add_options()("help,h", "this text")("set,s", po::value(&sets)->composing(),
                                            "override a value as for 'run' (repeatable)");
  std::string file;
  const po::variables_map vm = cli_detail::parseArgs(args, opts, "file", file);
  if (vm.count("help")) {
    out << opts << "\n";
    return kExitOk;
  }
  if (file.empty()) {
    err << "powderbed validate: missing the pipeline FILE\n";
    return kExitBadInput;
  }
  try {
    Loaded l = load(file, sets, std::nullopt, registry);
    std::size_t n = 0;
    for (const auto& node : l.spec.nodes)
      n += 1 + node.children.size();
    out << file << ": ok (" << n << " nodes"
        << (l.cases.empty() ? "" : ", " + std::to_string(l.cases.size()) + " sweep cases")
        << (l.spec.calibrate
                ? ", a calibration of " + std::to_string(l.spec.calibrate->parameters.size()) +
                      " parameter(s) against " + std::to_string(l.spec.calibrate->targets.size()) +
                      " target(s)"
                : "")
        << ")\n";
    return kExitOk;
  } catch (const ConfigError& e) {
    printDiagnostics(e, err);
    return kExitBadInput;
  }
}

std::string portTypes(const PortSpec& p) {
  std::string s;
  for (const auto& t : p.types)
    s += (s.empty() ? "" : " | ") + t;
  return s;
}

void describeModule(const ModuleInfo& m, std::ostream& out) {
  out << m.name << ": " << m.summary << "\n";
  for (const auto& p : m.inputs)
    out << "  input  " << p.name << " (" << portTypes(p) << (p.required ? "" : ", optional")
        << ")  " << p.doc << "\n";
  for (const auto& p : m.outputs)
    out << "  output " << p.name << " (" << portTypes(p) << ")  " << p.doc << "\n";
  for (const auto& s : m.params) {
    out << "  param  " << s.name << " [" << paramTypeName(s.type);
    if (s.type == ParamType::kReal || s.type == ParamType::kVector3 ||
        s.type == ParamType::kRealList)
      out << ", " << kindName(s.unit);
    out << "]";
    if (s.default_text) {
      out << " = " << *s.default_text;
    } else if (s.required()) {
      out << " (required)";
    } else {
      out << " (optional)";
    }
    const std::string r = s.rangeText();
    if (!r.empty()) out << "; " << r;
    out << "\n         " << s.doc << "\n";
  }
}

int cmdModules(const std::vector<std::string>& args, const ModuleRegistry& registry,
               std::ostream& out, std::ostream& err) {
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    out << "powderbed modules [NAME]: list modules (or one) with ports and parameters\n";
    return kExitOk;
  }
  if (!args.empty()) {
    const ModuleInfo* m = registry.find(args[0]);
    if (!m) {
      err << "powderbed modules: no module '" << args[0] << "'\n";
      return kExitBadInput;
    }
    describeModule(*m, out);
    return kExitOk;
  }
  bool first = true;
  for (const ModuleInfo* m : registry.all()) {
    if (!first) out << "\n";
    first = false;
    describeModule(*m, out);
  }
  return kExitOk;
}

int cmdConfig(const std::vector<std::string>& args, const ModuleRegistry& registry,
              std::ostream& out, std::ostream& err) {
  po::options_description opts("powderbed config --default MODULE");
  std::string module;
  opts.add_options()("help,h", "this text")("default", po::value(&module),
                                            "print a commented node section for MODULE");
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(opts).run(), vm);
  po::notify(vm);
  if (vm.count("help")) {
    out << opts << "\n";
    return kExitOk;
  }
  if (module.empty()) {
    err << "powderbed config: give --default MODULE\n";
    return kExitBadInput;
  }
  const ModuleInfo* m = registry.find(module);
  if (!m) {
    err << "powderbed config: no module '" << module << "'\n";
    return kExitBadInput;
  }
  out << "# " << m->name << ": " << m->summary << "\n";
  out << "nodes:\n  " << m->name << ":\n    module: " << m->name << "\n";
  if (!m->inputs.empty()) {
    out << "    inputs:\n";
    for (const auto& p : m->inputs)
      out << "      # " << p.doc << " (" << portTypes(p)
          << (p.required ? ", required" : ", optional") << ")\n      " << (p.required ? "" : "# ")
          << p.name << ": SOURCE_NODE." << p.name << "\n";
  }
  for (const auto& p : m->outputs)
    out << "    # output " << p.name << " (" << portTypes(p) << "): " << p.doc << "\n";
  out << "    params:\n" << commentedDefaults(m->params, 6);
  return kExitOk;
}

std::string usage(const ModuleRegistry& registry) {
  std::string u = kUsage;
  if (registry.commands().empty()) return u;
  std::string extra;
  for (const auto& [name, c] : registry.commands())
    extra += "  " + c.summary + "\n";
  const std::size_t at = u.find("\n  --version");
  return u.insert(at, extra);
}

}  // namespace

int runCli(int argc, const char* const* argv, const ModuleRegistry& registry, std::ostream& out,
           std::ostream& err) {
  std::vector<std::string> args(argv + std::min(argc, 1), argv + argc);
  if (args.empty()) {
    err << kUsage;
    return kExitBadInput;
  }
  const std::string cmd = args[0];
  args.erase(args.begin());
  try {
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
      out << usage(registry);
      return kExitOk;
    }
    if (cmd == "--version" || cmd == "version") {
      out << "powderbed " << versionString() << " (" << commitString() << ")\n";
      return kExitOk;
    }
    if (cmd == "run") return cmdRun(args, registry, out, err);
    if (cmd == "validate") return cmdValidate(args, registry, out, err);
    if (cmd == "modules") return cmdModules(args, registry, out, err);
    if (cmd == "config") return cmdConfig(args, registry, out, err);
    if (cmd == "status") return cmdStatus(args, out, err);
    const auto c = registry.commands().find(cmd);
    if (c != registry.commands().end()) return c->second.run(args, out, err);
    err << "powderbed: unknown command '" << cmd << "'\n" << usage(registry);
    return kExitBadInput;
  } catch (const po::error& e) {
    err << "powderbed " << cmd << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    err << "powderbed " << cmd << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    err << "powderbed " << cmd << ": " << e.what() << "\n";
    return kExitRunFailed;
  }
}

}  // namespace powderbed
