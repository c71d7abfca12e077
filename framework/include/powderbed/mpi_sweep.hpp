// Running under mpirun (or srun): the ranks of the launch, and a sweep's cases spread
// over them. No MPI type appears here; a build without MPI, and a process not started by
// a launcher, are rank 0 of 1 and run as before.
#pragma once

#include <string>
#include <vector>

#include "powderbed/runner.hpp"

namespace powderbed {

struct MpiWorld {
  int rank = 0, size = 1;
  bool active() const { return size > 1; }
};

/// True when this build has MPI.
bool mpiBuilt();
/// Joins the launch when the process was started by an MPI launcher (Open MPI's mpirun,
/// PMI or PMIx: srun) and the build has MPI; otherwise rank 0 of 1. Idempotent; MPI is
/// finalised at exit.
MpiWorld mpiWorld();
/// Waits for every rank (no-op without a launch).
void mpiBarrier();
/// Rank 0's `text` on every rank (the run folder rank 0 chose).
std::string mpiBroadcast(const std::string& text);

/// The order a sweep's cases are handed out in: longest first by the modules' cost
/// hints (bodies x simulated time), the case order where the hints are equal or absent.
std::vector<std::size_t> caseOrder(const std::vector<SweepCase>& cases,
                                   const ModuleRegistry& registry);

/// The order the iterations of repeat `repeat` are handed out in over the ranks: longest
/// first by the cost hints of its nodes in each iteration's scope, in iteration order
/// where the hints are equal or absent.
std::vector<long long> iterationOrder(const PipelineSpec& spec, const std::string& repeat,
                                      long long count, const ModuleRegistry& registry);

/// Runs the cases of a sweep over the ranks; every rank calls it with the same cases.
/// Rank 0 hands out cases one at a time, longest first, to whichever rank asks (itself
/// included, on a thread of its own), collects the results and writes summary.csv,
/// config.resolved.yaml and the report; each case runs on one rank with
/// options.threads threads in <run_dir>/<case>. A case's seed is the case's, never the
/// rank's, so each case is the serial run's bit for bit. Every rank returns the total.
RunResult runSweepOverRanks(const PipelineSpec& spec, const std::vector<SweepCase>& cases,
                            const ModuleRegistry& registry, const RunOptions& options,
                            const MpiWorld& world);

/// Runs a pipeline without a sweep over the ranks; every rank calls it. Rank 0 runs the
/// pipeline and hands the iterations of each independent repeat (independentRepeat) out
/// one at a time, longest first (iterationOrder), to whichever rank is free (itself included, on a
/// thread of its own); the other ranks run those iterations (runRepeatIteration) until rank 0 is
/// done. Every iteration is the serial run's bit for bit (its seed comes from its node paths, never
/// from the rank); rank 0 reads each back in order and writes metrics.json, the
/// iteration table and the report as the serial run does. Every rank returns rank 0's
/// result.
RunResult runPipelineOverRanks(const PipelineSpec& spec, const ModuleRegistry& registry,
                               const RunOptions& options, const MpiWorld& world);

}  // namespace powderbed
