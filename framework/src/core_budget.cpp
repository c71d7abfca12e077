#include "powderbed/core_budget.hpp"

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

namespace powderbed {

double cgroupV2Quota(const std::string& cpu_max) {
  std::istringstream in(cpu_max);
  std::string quota;
  long long period = 0;
  if (!(in >> quota >> period) || quota == "max" || period <= 0) return 0.0;
  try {
    const long long q = std::stoll(quota);
    return q > 0 ? static_cast<double>(q) / static_cast<double>(period) : 0.0;
  } catch (const std::exception&) {
    return 0.0;
  }
}

double cgroupV1Quota(long long quota_us, long long period_us) {
  if (quota_us <= 0 || period_us <= 0) return 0.0;
  return static_cast<double>(quota_us) / static_cast<double>(period_us);
}

int usableCores(int online, int affinity, double quota) {
  int n = affinity > 0 ? affinity : std::max(1, online);
  if (quota > 0.0) n = std::min(n, static_cast<int>(std::floor(quota + 1e-9)));
  return std::max(1, n);
}

namespace {

std::string readFirstLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

// The tightest quota of this process's cgroup and its ancestors (a parent's limit binds
// its children), v2 and v1 alike; 0 when there is none.
double cgroupQuota() {
  std::ifstream in("/proc/self/cgroup");
  std::string line;
  double best = 0.0;
  auto take = [&](double q) {
    if (q > 0.0 && (best == 0.0 || q < best)) best = q;
  };
  while (std::getline(in, line)) {
    // hierarchy-ID:controllers:path
    const auto a = line.find(':'), b = line.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const std::string controllers = line.substr(a + 1, b - a - 1);
    std::string path = line.substr(b + 1);
    std::vector<std::string> dirs;
    for (;;) {
      dirs.push_back(path);
      if (path.empty() || path == "/") break;
      path = path.substr(0, path.rfind('/'));
    }
    for (const auto& d : dirs) {
      const std::string rel = d == "/" ? "" : d;
      if (controllers.empty()) {  // v2
        take(cgroupV2Quota(readFirstLine("/sys/fs/cgroup" + rel + "/cpu.max")));
      } else if (("," + controllers + ",").find(",cpu,") != std::string::npos) {
        for (const char* mount : {"/sys/fs/cgroup/cpu,cpuacct", "/sys/fs/cgroup/cpu"}) {
          const std::string base = std::string(mount) + rel;
          const std::string q = readFirstLine(base + "/cpu.cfs_quota_us");
          const std::string p = readFirstLine(base + "/cpu.cfs_period_us");
          if (q.empty() || p.empty()) continue;
          try {
            take(cgroupV1Quota(std::stoll(q), std::stoll(p)));
          } catch (const std::exception&) {
          }
          break;
        }
      }
    }
  }
  return best;
}

}  // namespace

CoreBudget coreBudget() {
  CoreBudget c;
  c.online = std::max(1, static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN)));
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) c.affinity = CPU_COUNT(&set);
  c.quota = cgroupQuota();
  c.usable = usableCores(c.online, c.affinity, c.quota);
  return c;
}

std::string CoreBudget::describe() const {
  char buf[160];
  char quota_text[64];
  if (quota > 0.0)
    std::snprintf(quota_text, sizeof quota_text, "cgroup CPU quota %.2f cores", quota);
  else
    std::snprintf(quota_text, sizeof quota_text, "no cgroup CPU quota");
  std::snprintf(buf, sizeof buf, "%d core%s (affinity %d of %d CPUs, %s)", usable,
                usable == 1 ? "" : "s", affinity > 0 ? affinity : online, online, quota_text);
  return buf;
}

}  // namespace powderbed
