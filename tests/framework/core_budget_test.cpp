// The cores a process may use: affinity mask and cgroup quota (issue 20).
#include <gtest/gtest.h>
#include <sched.h>

#include "powderbed/core_budget.hpp"

using namespace powderbed;

TEST(CoreBudget, CgroupQuotasInCores) {
  EXPECT_DOUBLE_EQ(cgroupV2Quota("150000 100000"), 1.5);
  EXPECT_DOUBLE_EQ(cgroupV2Quota("200000 100000\n"), 2.0);
  EXPECT_EQ(cgroupV2Quota("max 100000"), 0.0);
  EXPECT_EQ(cgroupV2Quota(""), 0.0);
  EXPECT_EQ(cgroupV2Quota("junk"), 0.0);
  EXPECT_DOUBLE_EQ(cgroupV1Quota(50000, 100000), 0.5);
  EXPECT_EQ(cgroupV1Quota(-1, 100000), 0.0);
}

TEST(CoreBudget, UsableIsTheTightestLimitAndAtLeastOne) {
  EXPECT_EQ(usableCores(16, 0, 0.0), 16);  // nothing known but the machine
  EXPECT_EQ(usableCores(16, 4, 0.0), 4);   // taskset / Slurm --cpus-per-task
  EXPECT_EQ(usableCores(16, 8, 2.0), 2);   // docker --cpus=2
  EXPECT_EQ(usableCores(16, 8, 1.5), 1);   // a fraction rounds down
  EXPECT_EQ(usableCores(16, 8, 0.5), 1);   // but never below one
  EXPECT_EQ(usableCores(2, 3, 0.0), 3);    // the mask is what counts
}

TEST(CoreBudget, FollowsThisProcessAffinityMask) {
  cpu_set_t saved;
  ASSERT_EQ(sched_getaffinity(0, sizeof saved, &saved), 0);
  const CoreBudget all = coreBudget();
  EXPECT_EQ(all.affinity, CPU_COUNT(&saved));
  EXPECT_LE(all.usable, all.affinity);
  EXPECT_NE(all.describe().find("affinity"), std::string::npos);
  // Pinned to one CPU, as `taskset -c 0` or a one-CPU Slurm task would.
  cpu_set_t one;
  CPU_ZERO(&one);
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &saved)) {
      CPU_SET(c, &one);
      break;
    }
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
  const CoreBudget pinned = coreBudget();
  sched_setaffinity(0, sizeof saved, &saved);
  EXPECT_EQ(pinned.affinity, 1);
  EXPECT_EQ(pinned.usable, 1);
  EXPECT_EQ(pinned.describe().rfind("1 core (affinity 1 of", 0), 0u) << pinned.describe();
}
