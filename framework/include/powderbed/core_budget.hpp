// How many cores this process may really use: the CPUs of its affinity mask (taskset,
// Slurm's --cpus-per-task, a container's cpuset) and its cgroup's CPU quota (Docker's
// --cpus, Kubernetes limits), not the machine's count. More threads than that only wait
// for each other (issue 20).
#pragma once

#include <string>

namespace powderbed {

struct CoreBudget {
  int online = 1;      // CPUs the machine has online
  int affinity = 0;    // CPUs in this process's affinity mask (0: unknown)
  double quota = 0.0;  // the tightest cgroup CPU quota on the way to the root, in cores (0: none)
  int usable = 1;      // what threads may use: min(affinity, floor(quota)), at least 1
  /// "2 cores (affinity 2 of 2 CPUs, no cgroup CPU quota)".
  std::string describe() const;
};

/// Reads the affinity mask and the cgroup (v2 cpu.max, v1 cpu.cfs_quota_us) of this process.
CoreBudget coreBudget();

/// Cores of a cgroup v2 `cpu.max` ("150000 100000" -> 1.5); 0 for "max ..." or bad text.
double cgroupV2Quota(const std::string& cpu_max);
/// Cores of a cgroup v1 quota and period (microseconds); 0 for no quota (-1).
double cgroupV1Quota(long long quota_us, long long period_us);
/// min(affinity, floor(quota)), each where known (> 0), else `online`; at least 1. A
/// fraction of a core is rounded down: a thread beyond the quota is throttled mid-step.
int usableCores(int online, int affinity, double quota);

}  // namespace powderbed
