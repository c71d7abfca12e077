// The engine's thread team (thread_team.hpp): decisions from measured windows, checked on
// a simulated clock, and the engine's result unchanged by any change of team size.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "dem/engine.hpp"
#include "dem/thread_team.hpp"

using namespace powderbed;
using namespace powderbed::dem;

namespace {

// A simulated machine: a step takes step_s(size) of wall time, and the stepping thread
// gets `share` of a core while it runs on the full team with another process beside it.
struct Machine {
  double wall = 0.0, cpu = 0.0;
  double full_step_s = 1e-3, one_step_s = 1.6e-3;  // idle: two threads 1.6x one
  double contended_full_step_s = 4e-3;             // two threads behind a busy core
  bool busy = false;
  // The stepping thread's share on the full team beside a busy core: drawn from
  // [busy_share_lo, busy_share_hi] every 10 steps (it spins at the barriers while its
  // partner waits for the core, and a spin counts as CPU time).
  double busy_share_lo = 0.55, busy_share_hi = 0.55, busy_share = 0.55;
  std::mt19937 rng{5};
  long long full_steps = 0, steps = 0;

  void step(ThreadTeam& team) {
    const bool full = team.size() > 1;
    const double dt = !full ? one_step_s : busy ? contended_full_step_s : full_step_s;
    if (steps % 10 == 0)
      busy_share = std::uniform_real_distribution<double>(busy_share_lo, busy_share_hi)(rng);
    const double share = full && busy ? busy_share : 1.0;
    wall += dt;
    cpu += share * dt;
    full_steps += full;
    ++steps;
    team.afterStep(wall, cpu);
  }
  void restartIfFirst(ThreadTeam& team) {
    if (steps == 0) team.restart(wall, cpu);
  }
  // Steps until the team is full again (each quick check answered yes), for at most
  // `limit_s` of wall time; returns the wall time that took.
  double stepUntilFull(ThreadTeam& team, double limit_s) {
    const double t0 = wall;
    while (team.size() == 1 && wall < t0 + limit_s) {
      step(team);
      if (team.checkPending()) team.checked(true);
    }
    return wall - t0;
  }
  // n steps; the team's first window starts with the machine's first step.
  void run(ThreadTeam& team, int n) {
    restartIfFirst(team);
    for (int k = 0; k < n; ++k)
      step(team);
  }
};

// The team is full again within `within_s` of wall time (stepped for up to twice that),
// and stays full for `then` more steps, neither contended nor on one thread by choice.
void expectTheFullTeamWithin(ThreadTeam& team, Machine& m, double within_s, int then = 5000) {
  const double took = m.stepUntilFull(team, 2.0 * within_s);
  EXPECT_EQ(team.size(), 2);
  EXPECT_LT(took, within_s);
  m.run(team, then);
  EXPECT_EQ(team.size(), 2);
  EXPECT_FALSE(team.contended());
  EXPECT_FALSE(team.oneMeasuredFaster());
}

// The busy core comes free: the next probe (its check answered yes, where the team asks)
// comes within the longest hold (256 windows of 50 ms: 12.8 s) and measures the full team
// faster, and the team stays full.
void expectTheFullTeamOnceTheCoreIsFree(ThreadTeam& team, Machine& m) {
  m.busy = false;
  expectTheFullTeamWithin(team, m, 12.8 + 0.2);
}

}  // namespace

// An idle machine where two threads are 1.6x one: no trial before 100 windows (5 s), then
// trials of one thread that lose, each doubling the hold; they cost under 3 % of the run at
// the first trial and less later (the bound on an idle machine).
TEST(ThreadTeam, KeepsEveryThreadOnAnIdleMachine) {
  {
    ThreadTeam team(2);
    Machine m;
    m.run(team, 4800);  // 4.8 s
    EXPECT_EQ(m.full_steps, m.steps);
    EXPECT_EQ(team.trials(), 0);
  }
  for (int steps : {5500, 20000, 400000}) {
    ThreadTeam team(2);
    Machine m;
    m.run(team, steps);
    EXPECT_EQ(team.size(), 2);
    EXPECT_GT(team.windows(), 100);
    EXPECT_GE(team.trials(), 1);
    EXPECT_EQ(team.contendedWindows(), 0);
    EXPECT_FALSE(team.contended());
    EXPECT_FALSE(team.oneMeasuredFaster());
    // Against the full team all the way: the same steps in full_step_s each.
    const double all_full = static_cast<double>(m.steps) * m.full_step_s;
    EXPECT_LT(m.wall, 1.03 * all_full) << steps << " steps";
    if (steps == 400000) {
      EXPECT_LT(m.wall, 1.005 * all_full);
    }
  }
}

// The host's far state (this project's vCPUs at times): nothing else runs, both threads
// have their cores, and two threads are 10 % slower than one (--figure7: 3.163 s against
// 2.868 s). A trial finds it, and the run costs little more than one thread's.
TEST(ThreadTeam, RunsOnOneThreadWhereTheCoresGiveASecondNothing) {
  ThreadTeam team(2);
  Machine m;
  m.full_step_s = 1.1e-3, m.one_step_s = 1.0e-3;
  m.run(team, 200000);
  EXPECT_EQ(team.size(), 1);
  EXPECT_TRUE(team.oneMeasuredFaster());
  EXPECT_FALSE(team.contended());  // not a contention: no warning
  EXPECT_EQ(team.contendedWindows(), 0);
  const double all_one = static_cast<double>(m.steps) * m.one_step_s;
  EXPECT_LT(m.wall, 1.01 * all_one);
  EXPECT_LT(static_cast<double>(m.full_steps) / static_cast<double>(m.steps), 0.05);
}

// From the far state back to the near one: the next trial of the full team (after the
// quick check, answered yes) finds it within the longest hold (1,000 windows: 50 s), and the
// team stays full; back in the far state, a later trial finds that again.
TEST(ThreadTeam, FollowsTheHostBetweenItsNearAndFarStates) {
  ThreadTeam team(2);
  Machine m;
  m.full_step_s = 1.1e-3, m.one_step_s = 1.0e-3;
  m.run(team, 300000);
  ASSERT_TRUE(team.oneMeasuredFaster());
  m.full_step_s = 1.0e-3, m.one_step_s = 1.8e-3;  // near: 1.8x
  expectTheFullTeamWithin(team, m, 50.0 + 1.0, 50000);
  m.full_step_s = 1.1e-3, m.one_step_s = 1.0e-3;  // far again
  m.run(team, 200000);
  EXPECT_TRUE(team.oneMeasuredFaster());
}

// A process that comes while the team is on one thread by choice: the next trial's quick
// check is refused, and the team is on one thread for the contention from then on (probed
// as such, and reported), until the core is free again.
TEST(ThreadTeam, AProcessThatComesWhileOnOneThreadByChoiceIsSeenAtTheNextTrial) {
  ThreadTeam team(2);
  Machine m;
  m.full_step_s = 1.1e-3, m.one_step_s = 1.0e-3;
  m.contended_full_step_s = 30.0 * m.one_step_s;
  m.run(team, 100000);
  ASSERT_TRUE(team.oneMeasuredFaster());
  m.busy = true;
  const long long full_before = m.full_steps;
  for (int k = 0; k < 200000; ++k) {
    m.step(team);
    if (team.checkPending()) team.checked(!m.busy);
  }
  EXPECT_EQ(team.size(), 1);
  EXPECT_FALSE(team.oneMeasuredFaster());
  EXPECT_TRUE(team.contended());
  EXPECT_EQ(m.full_steps, full_before);  // not one step on the slow full team
  EXPECT_GE(team.refusedProbes(), 2);
  m.full_step_s = 1.0e-3, m.one_step_s = 1.6e-3;  // and a near state when the core is free
  expectTheFullTeamOnceTheCoreIsFree(team, m);
}

TEST(ThreadTeam, DropsToOneThreadWhileACoreIsBusyAndProbesRarely) {
  ThreadTeam team(2);
  Machine m;
  m.busy = true;
  m.run(team, 200000);
  EXPECT_EQ(team.size(), 1);
  EXPECT_TRUE(team.contended());
  // Wall time spent on the slow full team (probes): a few per cent of the run, with the
  // hold doubling up to 256 windows.
  const double probe_wall = static_cast<double>(m.full_steps) * m.contended_full_step_s;
  EXPECT_LT(probe_wall / m.wall, 0.03) << m.full_steps << " full-team steps of " << m.steps;
  // So the run is never slower than one thread would be, within the probes' cost.
  EXPECT_LT(m.wall, 1.03 * static_cast<double>(m.steps) * m.one_step_s);
}

// Measured on the Figure 7 benchmark with a core busy: the stepping thread's share on the
// full team was below 0.75 in most windows and above it in some probes (its spin at the
// barriers counts as CPU time). Such a probe must not be taken for a free core: it is
// judged by its rate, so the hold still doubles and the probes stay rare.
TEST(ThreadTeam, AProbeWhoseThreadSpinsAtTheBarriersIsJudgedByItsRate) {
  // As the benchmark: two threads 3.6x slower than one beside the busy core (26.9 s
  // against 7.5 s with a fixed team), the share on the full team anywhere in 0.55-0.95.
  auto contended = [](int steps) {
    Machine m;
    m.busy = true;
    m.contended_full_step_s = 3.6 * m.one_step_s;
    m.busy_share_lo = 0.55, m.busy_share_hi = 0.95;
    ThreadTeam team(2);
    m.run(team, steps);
    EXPECT_EQ(team.size(), 1);
    EXPECT_TRUE(team.contended());
    return m;
  };
  // A run as long as the benchmark's (about 9 s, 180 windows): within 3 % of one thread
  // (9.3 % when such probes reset the hold).
  const Machine brief = contended(5600);
  EXPECT_LT(brief.wall, 1.03 * static_cast<double>(brief.steps) * brief.one_step_s);
  // A long one: the probes cost under 1 %.
  const Machine m = contended(200000);
  const double probe_wall = static_cast<double>(m.full_steps) * m.contended_full_step_s;
  EXPECT_LT(probe_wall / m.wall, 0.01) << m.full_steps << " full-team steps of " << m.steps;
}

// The quick check before the start and before each probe (ThreadTeam::checkPending): a
// simulated machine answers it as the engine's empty parallel regions do, no while a core
// is busy, yes when free. A refused probe costs no window on the slow full team.
TEST(ThreadTeam, AQuickCheckSparesTheProbesOfABusyMachine) {
  Machine m;
  m.busy = true;
  m.contended_full_step_s = 30.0 * m.one_step_s;  // as measured on the Figure 7 benchmark
  ThreadTeam team(2);
  ASSERT_TRUE(team.checkPending());  // the start
  EXPECT_TRUE(team.checked(false));
  EXPECT_EQ(team.size(), 1);
  EXPECT_FALSE(team.checkPending());
  long long checks = 0;
  m.restartIfFirst(team);
  for (int k = 0; k < 200000; ++k) {
    m.step(team);
    if (team.checkPending()) {
      ++checks;
      team.checked(!m.busy);
    }
  }
  EXPECT_EQ(team.size(), 1);
  EXPECT_EQ(m.full_steps, 0);  // not one step on the slow full team
  EXPECT_EQ(team.refusedProbes(), checks + 1);
  // The hold doubled up to 256 windows: about 6,250 windows of 50 ms, so some 30 checks.
  EXPECT_GT(checks, 20);
  EXPECT_LT(checks, 40);
  expectTheFullTeamOnceTheCoreIsFree(team, m);
}

TEST(ThreadTeam, ACheckThatPassesLeavesTheTeamAsItWas) {
  ThreadTeam team(2);
  ASSERT_TRUE(team.checkPending());
  EXPECT_FALSE(team.checked(true));
  EXPECT_EQ(team.size(), 2);
  EXPECT_FALSE(team.checked(false));  // nothing pending: no effect
  EXPECT_EQ(team.size(), 2);
  EXPECT_EQ(team.refusedProbes(), 0);
  EXPECT_FALSE(ThreadTeam(1).checkPending());
}

TEST(ThreadTeam, ReturnsToTheFullTeamWhenTheCoreIsFreeAgain) {
  ThreadTeam team(2);
  Machine m;
  m.busy = true;
  m.run(team, 50000);
  ASSERT_EQ(team.size(), 1);
  expectTheFullTeamOnceTheCoreIsFree(team, m);
}

TEST(ThreadTeam, KeepsTheFullTeamWhenItIsFasterEvenWhenContended) {
  ThreadTeam team(2);
  Machine m;
  m.busy = true;
  m.contended_full_step_s = 1.2e-3;  // still faster than one thread (1.6e-3)
  m.run(team, 100000);
  EXPECT_EQ(team.size(), 2);
  EXPECT_GT(static_cast<double>(m.full_steps) / static_cast<double>(m.steps), 0.9);
}

// An idle but drifting VM: step times wander by +-15 % from window to window and the
// hypervisor steals a share now and then. The team may try one thread, but must not stay.
TEST(ThreadTeam, ADriftingIdleMachineKeepsTheFullTeam) {
  ThreadTeam team(2);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double wall = 0.0, cpu = 0.0, drift = 1.0;
  long long full_steps = 0, steps = 0;
  team.restart(wall, cpu);
  for (int k = 0; k < 400000; ++k) {
    if (k % 50 == 0) drift = 0.85 + 0.3 * u(rng);           // a new window's speed
    const bool stolen = k % 50 < 50 && (k / 50) % 23 == 7;  // one window in 23
    const double dt = drift * (team.size() > 1 ? 1e-3 : 1.6e-3);
    wall += dt;
    cpu += (stolen ? 0.7 : 1.0) * dt;
    full_steps += team.size() > 1;
    ++steps;
    team.afterStep(wall, cpu);
  }
  EXPECT_GT(team.contendedWindows(), 0);  // the dips were seen
  EXPECT_GT(static_cast<double>(full_steps) / static_cast<double>(steps), 0.97);
}

// The far state on a drifting VM: window speeds wander by +-15 %, more than the 10 % that
// one thread gains. Trials of four windows a side still find one thread most of the time,
// and the run stays close to one thread's cost (a fixed full team would cost 10 % more).
TEST(ThreadTeam, ADriftingFarStateStillFindsOneThread) {
  ThreadTeam team(2);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double wall = 0.0, cpu = 0.0, drift = 1.0, all_one = 0.0;
  long long full_steps = 0, steps = 0;
  team.restart(wall, cpu);
  for (int k = 0; k < 400000; ++k) {
    if (k % 50 == 0) drift = 0.85 + 0.3 * u(rng);
    const double dt = drift * (team.size() > 1 ? 1.1e-3 : 1e-3);
    wall += dt;
    cpu += dt;
    all_one += drift * 1e-3;
    full_steps += team.size() > 1;
    ++steps;
    team.afterStep(wall, cpu);
    if (team.checkPending()) team.checked(true);
  }
  EXPECT_EQ(team.contendedWindows(), 0);
  EXPECT_LT(static_cast<double>(full_steps) / static_cast<double>(steps), 0.1)
      << team.trials() << " trials";
  EXPECT_LT(wall, 1.01 * all_one);
}

TEST(ThreadTeam, OneThreadNeverChanges) {
  ThreadTeam team(1);
  Machine m;
  m.busy = true;
  m.run(team, 1000);
  EXPECT_EQ(team.size(), 1);
  EXPECT_EQ(team.windows(), 0);
  EXPECT_FALSE(team.contended());
}

namespace {

// A node of `cores` cores, `busy` of them taken by other jobs. A step on s threads takes
// one_step_s / s while the s threads get a core each, and `stall` times that once one of
// them waits for a core at the barriers. The stepping thread's share stays 1 throughout:
// it spins at the barriers while the waiting thread's core is taken, so the share cannot
// see one busy core of many. The quick check answers as the engine's does: the largest
// team that gets its cores.
struct Node {
  int cores = 16, busy = 0;
  double one_step_s = 16e-3, stall = 4.0;  // 16 threads: 1 ms a step
  double wall = 0.0, cpu = 0.0;
  long long steps = 0, checks = 0;
  double stepSeconds(int s) const {
    return s + busy <= cores ? one_step_s / s : stall * one_step_s / s;
  }
  void step(ThreadTeam& team) {
    if (steps == 0) team.restart(wall, cpu);
    const double dt = stepSeconds(team.size());
    wall += dt, cpu += dt;
    ++steps;
    team.afterStep(wall, cpu);
    if (team.checkPending()) {
      ++checks;
      team.checkedSize(cores - busy);
    }
  }
  // Steps until the team runs on `size` threads (or `differs`: on any other), for at most
  // `limit_s` of wall time; returns the wall time that took.
  double stepUntil(ThreadTeam& team, int size, double limit_s, bool differs = false) {
    const double t0 = wall;
    while ((team.size() == size) == differs && wall < t0 + limit_s)
      step(team);
    return wall - t0;
  }
  // Steps for `seconds` of wall time; returns the steps.
  long long runFor(ThreadTeam& team, double seconds) {
    const double until = wall + seconds;
    const long long before = steps;
    while (wall < until)
      step(team);
    return steps - before;
  }
};

}  // namespace

// One core of 16 taken by another job from the start: the team runs on 15 threads, not
// on one (it did: the start's check said no, and each probe's after it), within 1 % of a
// fixed team of 15; and on 16 again once the core is free, within the longest hold.
TEST(ThreadTeam, ABusyCoreOfSixteenCostsOneThreadNotFifteen) {
  ThreadTeam team(16);
  Node n;
  n.busy = 1;
  const long long steps = n.runFor(team, 600.0);
  EXPECT_EQ(team.size(), 15);
  EXPECT_TRUE(team.contended());
  EXPECT_LT(n.wall, 1.01 * static_cast<double>(steps) * n.stepSeconds(15));
  n.busy = 0;
  EXPECT_LT(n.stepUntil(team, 16, 30.0), 12.8 + 0.5);  // the longest hold
  EXPECT_EQ(team.size(), 16);
  n.runFor(team, 60.0);
  EXPECT_EQ(team.size(), 16);
  EXPECT_FALSE(team.contended());
}

// Two jobs arrive while the full team runs, then leave: the next quick check (every 100
// windows of the full team: 5 s) finds the team that gets its cores, and the probes find
// the full team again once they are gone. On a free node the checks cost nothing, and
// the trials of one thread lose, so the team stays at 16.
TEST(ThreadTeam, CoresTakenWhileTheFullTeamRunsAreFoundAtTheNextCheck) {
  ThreadTeam team(16);
  Node n;
  n.runFor(team, 200.0);
  EXPECT_EQ(team.size(), 16);
  EXPECT_FALSE(team.contended());
  EXPECT_GT(n.checks, 30);
  EXPECT_GE(team.trials(), 1);
  n.busy = 2;
  // Within 100 windows of 50 ms (each ends on the step that passes 50 ms).
  EXPECT_LT(n.stepUntil(team, 16, 20.0, true), 5.0 + 0.5);
  EXPECT_EQ(team.size(), 14);
  // Against a fixed team of 14 over the next 10 minutes (the probes of 16 cost under 1 %).
  const double w0 = n.wall;
  const long long steps = n.runFor(team, 600.0);
  EXPECT_EQ(team.size(), 14);
  EXPECT_LT(n.wall - w0, 1.01 * static_cast<double>(steps) * n.stepSeconds(14));
  n.busy = 0;
  EXPECT_LT(n.stepUntil(team, 16, 30.0), 12.8 + 0.5);
  EXPECT_EQ(team.size(), 16);
}

// Changing the team size between any two steps (not at neighbour rebuilds) leaves every
// bit of the state as one thread computes it (spheres on a wall here; fibres in
// dem_fibre_test.cpp).
TEST(DemEngine, ChangingTheTeamSizeMidRunGivesBitIdenticalStates) {
  std::ifstream in(std::string(POWDERBED_SOURCE_DIR) + "/../shared/data/bed16k.xyz");
  ASSERT_TRUE(in) << "needs ../shared/data/bed16k.xyz beside the checkout";
  MaterialTable t;
  const auto pa12 = t.find("PA12");
  BodyStore b;
  std::string line;
  while (std::getline(in, line) && b.size() < 3000) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    double x, y, z, r;
    ss >> x >> y >> z >> r;
    b.addSphere({x, y, z}, r, pa12, 1020.0);
  }
  WallSpec floor;
  floor.material = t.find("steel_316L");
  auto run = [&](int threads, bool switching) {
    EngineSettings s;
    s.dt = 1e-7;
    s.threads = threads;
    s.adaptive_threads = false;
    s.parallel_min_bodies = 0;
    s.periodic = {true, true, false};
    s.periodic_hi = {1.2e-3, 1.2e-3, 0};
    Engine eng(b, t, s, {floor});
    // Stirred, so that contacts change and the lists are rebuilt between the switches.
    for (std::size_t i = 0; i < b.size(); ++i) {
      const double a = 0.7 * static_cast<double>(i);
      eng.setVelocity(b.id[i], {0.3 * std::cos(a), 0.3 * std::sin(a), -0.1}, {0, 0, 0});
    }
    const int sizes[] = {1, 2, 1, 2};
    for (int k = 0; k < 4; ++k) {
      if (switching) eng.setTeamSize(sizes[k]);
      EXPECT_EQ(eng.threadsInUse(), switching ? sizes[k] : threads);
      eng.step(137 + 61 * k);
    }
    EXPECT_GT(eng.stats().rebuilds, 4);
    return eng.snapshot();
  };
  const BedProduct one = run(1, false), switched = run(2, true);
  ASSERT_EQ(one.bodies.size(), switched.bodies.size());
  EXPECT_EQ(one.bodies.px, switched.bodies.px);
  EXPECT_EQ(one.bodies.py, switched.bodies.py);
  EXPECT_EQ(one.bodies.pz, switched.bodies.pz);
  EXPECT_EQ(one.bodies.vx, switched.bodies.vx);
  EXPECT_EQ(one.bodies.wz, switched.bodies.wz);
  EXPECT_EQ(one.contacts.size(), switched.contacts.size());
  EXPECT_GT(one.contacts.size(), 500u);
}

TEST(DemEngine, ContentionNoteNamesTheCauseAndTheTeam) {
  Engine::TeamReport r;
  r.requested = 2;
  r.in_use = 2;
  EXPECT_EQ(contentionNote(r), "");
  r.contended = true;
  r.in_use = 1;
  EXPECT_EQ(contentionNote(r),
            "another process is competing for the cores: running on 1 of 2 threads, which "
            "measured faster");
  r.in_use = 2;
  r.core_share = 0.55;
  EXPECT_EQ(contentionNote(r),
            "another process is competing for the cores: the stepping thread had 55 % of a core");
  r.requested = 16, r.in_use = 15;
  EXPECT_EQ(contentionNote(r),
            "another process is competing for the cores: running on 15 of 16 threads, as many "
            "as got a core each");
  r.requested = 2;
  // One thread by choice, with nothing competing: a note for the log, and no contention.
  r = Engine::TeamReport{};
  r.requested = 2;
  r.in_use = 1;
  EXPECT_EQ(oneThreadNote(r), "");
  r.one_measured_faster = true;
  EXPECT_EQ(oneThreadNote(r),
            "running on 1 of 2 threads: with nothing else competing, one thread measured "
            "faster than 2 on these cores (tried again now and then)");
  EXPECT_EQ(contentionNote(r), "");
  r.in_use = 2;
  EXPECT_EQ(oneThreadNote(r), "");
}
