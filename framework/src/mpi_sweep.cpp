#include "powderbed/mpi_sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

#include "powderbed/interrupt.hpp"
#include "resume_records.hpp"
#include "sweep_parts.hpp"

#ifdef POWDERBED_HAVE_MPI
// The C API only (no C++ bindings, which Open MPI would otherwise pull in).
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace powderbed {

namespace {

// A node's cost hint, or none.
CostHint nodeCost(const NodeSpec& n, const ModuleRegistry& registry, const VariableScope& scope) {
  const ModuleInfo* info = registry.find(n.module);
  if (!info || !info->cost) return {};
  std::vector<Diagnostic> errors;
  const Params p = resolveParams(info->params, &n.params, scope, n.name, n.mark, errors);
  if (!errors.empty()) return {};
  try {
    return info->cost(p);
  } catch (const std::exception&) {
    return {};
  }
}

double caseCost(const SweepCase& c, const ModuleRegistry& registry) {
  std::vector<Diagnostic> errors;
  const VariableScope scope = pipelineVariables(c.spec, errors);
  if (!errors.empty()) return 0.0;
  double bodies = 0.0, steps = 0.0;
  for (const NodeSpec& n : c.spec.nodes) {
    if (n.is_repeat) {
      // The iterations' cost is the first iteration's times the count.
      const long long count = repeatCount(n, scope, errors);
      const VariableScope first = repeatScope(n, 0, std::max(1LL, count), scope, errors);
      if (!errors.empty()) return 0.0;
      for (const NodeSpec& ch : n.children) {
        const CostHint h = nodeCost(ch, registry, first);
        bodies += h.bodies * static_cast<double>(count);
        steps += h.steps() * static_cast<double>(count);
      }
      continue;
    }
    const CostHint h = nodeCost(n, registry, scope);
    bodies += h.bodies;
    steps += h.steps();
  }
  return std::max(bodies, 1.0) * steps;
}

// Iteration k's cost hint (bodies x steps over the repeat's nodes), 0 where a node gives
// none.
double iterationCost(const NodeSpec& repeat, long long k, long long count,
                     const ModuleRegistry& registry, const VariableScope& scope) {
  std::vector<Diagnostic> errors;
  const VariableScope is = repeatScope(repeat, k, count, scope, errors);
  if (!errors.empty()) return 0.0;
  double bodies = 0.0, steps = 0.0;
  for (const NodeSpec& ch : repeat.children) {
    const CostHint h = nodeCost(ch, registry, is);
    bodies += h.bodies;
    steps += h.steps();
  }
  return std::max(bodies, 1.0) * steps;
}

}  // namespace

std::vector<long long> iterationOrder(const PipelineSpec& spec, const std::string& repeat,
                                      long long count, const ModuleRegistry& registry) {
  std::vector<long long> order(static_cast<std::size_t>(std::max(0LL, count)));
  for (std::size_t k = 0; k < order.size(); ++k)
    order[k] = static_cast<long long>(k);
  const NodeSpec* n = nullptr;
  for (const NodeSpec& x : spec.nodes)
    if (x.name == repeat && x.is_repeat) n = &x;
  std::vector<Diagnostic> errors;
  const VariableScope scope = pipelineVariables(spec, errors);
  if (!n || !errors.empty()) return order;
  std::vector<double> cost(order.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    cost[k] = iterationCost(*n, static_cast<long long>(k), count, registry, scope);
  std::stable_sort(order.begin(), order.end(), [&](long long a, long long b) {
    return cost[static_cast<std::size_t>(a)] > cost[static_cast<std::size_t>(b)];
  });
  return order;
}

std::vector<std::size_t> caseOrder(const std::vector<SweepCase>& cases,
                                   const ModuleRegistry& registry) {
  std::vector<double> cost(cases.size());
  for (std::size_t c = 0; c < cases.size(); ++c)
    cost[c] = caseCost(cases[c], registry);
  std::vector<std::size_t> order(cases.size());
  for (std::size_t c = 0; c < order.size(); ++c)
    order[c] = c;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  return order;
}

#ifdef POWDERBED_HAVE_MPI

bool mpiBuilt() {
  return true;
}

namespace {
constexpr int kTagToRoot = 11, kTagToWorker = 12;

bool launchedByMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

void finalize() {
  int done = 0;
  MPI_Finalized(&done);
  if (!done) MPI_Finalize();
}

// Waits for a message with `tag` without spinning a core (MPI's blocking receive polls).
MPI_Status waitFor(int source, int tag) {
  MPI_Status st;
  for (int flag = 0;;) {
    MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) return st;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

std::string receiveText(int source, int tag, int* from) {
  const MPI_Status st = waitFor(source, tag);
  int n = 0;
  MPI_Get_count(&st, MPI_CHAR, &n);
  std::string s(static_cast<std::size_t>(n), '\0');
  MPI_Recv(s.data(), n, MPI_CHAR, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  if (from) *from = st.MPI_SOURCE;
  return s;
}

void sendText(const std::string& s, int dest, int tag) {
  MPI_Send(s.data(), static_cast<int>(s.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD);
}
}  // namespace

MpiWorld mpiWorld() {
  static const MpiWorld world = [] {
    MpiWorld w;
    if (!launchedByMpi()) return w;
    int ready = 0;
    MPI_Initialized(&ready);
    if (!ready) {
      int provided = 0;
      // Only the main thread calls MPI; the cases run on other threads.
      MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
      std::atexit(finalize);
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &w.size);
    return w;
  }();
  return world;
}

void mpiBarrier() {
  if (!mpiWorld().active()) return;
  // MPI_Barrier polls a core for as long as the slowest rank takes (rank 0 writing the
  // sweep's report); a non-blocking barrier tested every 20 ms does not.
  MPI_Request request;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

std::string mpiBroadcast(const std::string& text) {
  if (!mpiWorld().active()) return text;
  int n = static_cast<int>(text.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string out = text;
  out.resize(static_cast<std::size_t>(n));
  MPI_Bcast(out.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
  return out;
}

namespace sweep_detail {

std::vector<std::optional<RunResult>> runCasesOverRanks(const std::vector<SweepCase>& cases,
                                                        const ModuleRegistry& registry,
                                                        const RunOptions& options,
                                                        const MpiWorld& world,
                                                        const CasesDone& on_done) {
  if (!world.active())
    return runCasesOnThreads(cases, registry, options, planCases(cases, registry, options.threads),
                             on_done);
  const int threads = std::max(1, options.threads);
  std::vector<std::optional<RunResult>> results(cases.size());
  if (world.rank != 0) {
    // Ask for a case, run it, send its result with the next request, until told to stop.
    std::string msg = "ready";
    while (true) {
      sendText(msg, 0, kTagToRoot);
      const std::string reply = receiveText(0, kTagToWorker, nullptr);
      const long long c = std::atoll(reply.c_str());
      if (c < 0 || c >= static_cast<long long>(cases.size())) break;
      const RunResult r =
          runCase(cases[static_cast<std::size_t>(c)], registry, options, threads, nullptr);
      msg = "done " + std::to_string(c) + "\n" + resume_detail::encodeResult(r);
    }
    // Then every case's result, one message each ("-" for a case that did not run).
    for (auto& r : results) {
      const std::string text = receiveText(0, kTagToWorker, nullptr);
      if (text != "-") r = resume_detail::decodeResult(text);
    }
    return results;
  }

  const std::vector<std::size_t> order = caseOrder(cases, registry);
  std::mutex mutex;
  std::deque<std::size_t> queue(order.begin(), order.end());
  auto take = [&]() -> std::optional<std::size_t> {
    std::lock_guard<std::mutex> lock(mutex);
    if (queue.empty() || stopRequested()) return std::nullopt;
    const std::size_t c = queue.front();
    queue.pop_front();
    return c;
  };
  auto store = [&](std::size_t c, RunResult r) {
    std::lock_guard<std::mutex> lock(mutex);
    results[c] = std::move(r);
    if (on_done) on_done(results);
  };
  // Rank 0 works too, on a thread that makes no MPI call.
  std::thread local([&] {
    while (auto c = take())
      store(*c, runCase(cases[*c], registry, options, threads, nullptr));
  });
  for (int active = world.size - 1; active > 0;) {
    int from = 0;
    const std::string msg = receiveText(MPI_ANY_SOURCE, kTagToRoot, &from);
    if (msg.rfind("done ", 0) == 0) {
      const std::size_t nl = msg.find('\n');
      const auto c = static_cast<std::size_t>(std::atoll(msg.c_str() + 5));
      try {
        store(c, resume_detail::decodeResult(nl == std::string::npos ? "" : msg.substr(nl + 1)));
      } catch (const std::exception& e) {
        RunResult bad;
        bad.status = RunResult::Status::kFailed;
        bad.message = "rank " + std::to_string(from) + ": " + e.what();
        store(c, bad);
      }
    }
    const auto next = take();
    if (next)
      options.logger->info("sweep", cases[*next].name + " on rank " + std::to_string(from));
    else
      --active;
    sendText(next ? std::to_string(*next) : "-1", from, kTagToWorker);
  }
  local.join();
  for (const auto& r : results) {
    const std::string text = r ? resume_detail::encodeResult(*r) : std::string("-");
    for (int k = 1; k < world.size; ++k)
      sendText(text, k, kTagToWorker);
  }
  return results;
}

}  // namespace sweep_detail

namespace {
// Rank 0: iterations 0..count-1 of `repeat` over the ranks, in order as ranks come free.
std::vector<RunResult> farmIterations(const PipelineSpec& spec, const ModuleRegistry& registry,
                                      const RunOptions& options, const MpiWorld& world,
                                      const std::string& repeat, long long count) {
  std::vector<std::optional<RunResult>> done(static_cast<std::size_t>(std::max(0LL, count)));
  const std::vector<long long> order = iterationOrder(spec, repeat, count, registry);
  std::mutex mutex;
  std::size_t next = 0;
  auto take = [&]() -> std::optional<long long> {
    std::lock_guard<std::mutex> lock(mutex);
    if (next >= order.size() || stopRequested()) return std::nullopt;
    return order[next++];
  };
  options.logger->info(repeat, std::to_string(count) + " independent iterations over " +
                                   std::to_string(world.size) +
                                   " MPI ranks, longest first by the cost hints");
  auto handOut = [&](int rank) {
    const auto k = take();
    if (!k) return false;
    options.logger->info(
        repeat, "iteration " + std::to_string(*k + 1) + " on rank " + std::to_string(rank));
    sendText("iteration " + std::to_string(*k) + " " + repeat, rank, kTagToWorker);
    return true;
  };
  int busy = 0;
  for (int rank = 1; rank < world.size; ++rank)
    busy += handOut(rank) ? 1 : 0;
  // Rank 0 works too, on a thread that makes no MPI call.
  std::thread local([&] {
    while (auto k = take()) {
      RunResult r = runRepeatIteration(spec, registry, options, repeat, *k);
      std::lock_guard<std::mutex> lock(mutex);
      done[static_cast<std::size_t>(*k)] = std::move(r);
    }
  });
  while (busy > 0) {
    int from = 0;
    const std::string msg = receiveText(MPI_ANY_SOURCE, kTagToRoot, &from);
    const std::size_t nl = msg.find('\n');
    const auto k = static_cast<std::size_t>(std::atoll(msg.c_str() + 5));  // "done K\n..."
    RunResult r;
    try {
      r = resume_detail::decodeResult(nl == std::string::npos ? "" : msg.substr(nl + 1));
    } catch (const std::exception& e) {
      r.status = RunResult::Status::kFailed;
      r.message = "rank " + std::to_string(from) + ": " + e.what();
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (k < done.size()) done[k] = std::move(r);
    }
    --busy;
    busy += handOut(from) ? 1 : 0;
  }
  local.join();
  std::vector<RunResult> out(done.size());
  for (std::size_t k = 0; k < done.size(); ++k) {
    if (done[k]) {
      out[k] = std::move(*done[k]);
    } else {
      out[k].status = RunResult::Status::kInterrupted;
      out[k].message = "interrupted before iteration " + std::to_string(k + 1) + " began";
    }
  }
  return out;
}
}  // namespace

RunResult runPipelineOverRanks(const PipelineSpec& spec, const ModuleRegistry& registry,
                               const RunOptions& options, const MpiWorld& world) {
  if (!world.active()) return runPipeline(spec, registry, options);
  if (world.rank != 0) {
    // Run the iterations rank 0 sends until it sends its result.
    while (true) {
      const std::string msg = receiveText(0, kTagToWorker, nullptr);
      if (msg.rfind("iteration ", 0) != 0)
        return resume_detail::decodeResult(msg.substr(std::min(msg.size(), msg.find('\n') + 1)));
      char* end = nullptr;
      const long long k = std::strtoll(msg.c_str() + 10, &end, 10);
      const std::string repeat = end && *end == ' ' ? std::string(end + 1) : std::string();
      const RunResult r = runRepeatIteration(spec, registry, options, repeat, k);
      sendText("done " + std::to_string(k) + "\n" + resume_detail::encodeResult(r), 0, kTagToRoot);
    }
  }
  RunOptions o = options;
  o.iteration_farm = [&](const std::string& repeat, long long count) {
    return farmIterations(spec, registry, options, world, repeat, count);
  };
  RunResult r;
  try {
    r = runPipeline(spec, registry, o);
  } catch (...) {
    RunResult failed;
    failed.status = RunResult::Status::kFailed;
    failed.message = "rank 0 stopped";
    for (int k = 1; k < world.size; ++k)
      sendText("end\n" + resume_detail::encodeResult(failed), k, kTagToWorker);
    throw;
  }
  for (int k = 1; k < world.size; ++k)
    sendText("end\n" + resume_detail::encodeResult(r), k, kTagToWorker);
  return r;
}

RunResult runSweepOverRanks(const PipelineSpec& spec, const std::vector<SweepCase>& cases,
                            const ModuleRegistry& registry, const RunOptions& options,
                            const MpiWorld& world) {
  if (world.rank == 0) {
    options.logger->info("sweep", std::to_string(cases.size()) + " cases over " +
                                      std::to_string(world.size) + " MPI ranks, " +
                                      std::to_string(std::max(1, options.threads)) +
                                      " thread(s) each, longest first by the cost hints");
    sweep_detail::writeResolved(spec, options.run_dir);
  }
  const auto results = sweep_detail::runCasesOverRanks(
      cases, registry, options, world,
      [&](const auto& so_far) { sweep_detail::writeSummary(options.run_dir, cases, so_far); });
  // Every rank exits with the sweep's status.
  RunResult total = sweep_detail::total(cases, results);
  if (world.rank == 0 &&
      std::any_of(results.begin(), results.end(), [](const auto& r) { return r.has_value(); })) {
    sweep_detail::writeSummary(options.run_dir, cases, results);
    sweep_detail::finish(registry, options);
  }
  return total;
}

#else

bool mpiBuilt() {
  return false;
}
MpiWorld mpiWorld() {
  return {};
}
void mpiBarrier() {}
std::string mpiBroadcast(const std::string& text) {
  return text;
}
RunResult runSweepOverRanks(const PipelineSpec& spec, const std::vector<SweepCase>& cases,
                            const ModuleRegistry& registry, const RunOptions& options,
                            const MpiWorld&) {
  return runSweep(spec, cases, registry, options);
}
RunResult runPipelineOverRanks(const PipelineSpec& spec, const ModuleRegistry& registry,
                               const RunOptions& options, const MpiWorld&) {
  return runPipeline(spec, registry, options);
}
namespace sweep_detail {
std::vector<std::optional<RunResult>> runCasesOverRanks(const std::vector<SweepCase>& cases,
                                                        const ModuleRegistry& registry,
                                                        const RunOptions& options, const MpiWorld&,
                                                        const CasesDone& on_done) {
  return runCasesOnThreads(cases, registry, options, planCases(cases, registry, options.threads),
                           on_done);
}
}  // namespace sweep_detail

#endif

}  // namespace powderbed
